"""The release this package is (pyproject.toml says the same)."""

__version__ = "0.2.0"
