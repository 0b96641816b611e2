"""Channel parameter presets (TOML), one file per dissertation table."""
