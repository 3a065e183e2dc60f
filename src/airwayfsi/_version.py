"""Package version (kept in step with pyproject.toml)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("airwayfsi")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.1.0"
