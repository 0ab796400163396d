"""The installed package's version (its metadata), for run headers and ``--version``."""

import importlib.metadata

try:
    __version__ = importlib.metadata.version("steerable")
except importlib.metadata.PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0.0.0+unknown"
