"""The installed filmflow version, in a module of its own that imports nothing of filmflow:
the package namespace, the run files (filmflow.io), the checkpoints (filmflow.checkpoint), the
sweep summaries and the figures all read it from here, so none of them imports another for it."""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("filmflow")
except _metadata.PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0+unknown"


def version():
    """The installed filmflow version (the ``version`` of setup.cfg)."""
    return __version__
