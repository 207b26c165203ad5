"""Embedded configuration presets (TOML)."""
