"""Built-in scenarios and reference data (installed as the package ``ssa.data``)."""

from pathlib import Path


def data_dir() -> Path:
    """The installed data package ``ssa.data`` (``data/`` of the source tree) on disk."""
    return Path(__file__).resolve().parent
