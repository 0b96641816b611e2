"""Bundled scenarios (TOML), listed by ``skyground list``."""
