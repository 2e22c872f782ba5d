"""Small shared helpers: configuration validation and atomic file output."""

from solonav.utils.io import atomic_write_bytes, atomic_write_text
from solonav.utils.validation import ConfigError, check_finite, check_in, check_positive, config_from_dict

__all__ = [
    "ConfigError",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_finite",
    "check_in",
    "check_positive",
    "config_from_dict",
]
