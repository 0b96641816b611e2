"""skyground bridge package."""
