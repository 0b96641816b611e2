"""skyground mission package."""
