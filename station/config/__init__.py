"""Configuration: TOML files validated once at load into frozen models."""

from station.config.base import ConfigError, ConfigModel, load_model, read_toml, validate_data

__all__ = ["ConfigError", "ConfigModel", "load_model", "read_toml", "validate_data"]
