"""skyground vehicles package."""
