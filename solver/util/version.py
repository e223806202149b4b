"""The package version (pyproject.toml carries the same number; a test checks they agree)."""
__version__ = "0.3.0"
