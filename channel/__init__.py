"""skyground channel package."""
