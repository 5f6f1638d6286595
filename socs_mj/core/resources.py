"""Locate the bundled MJCF models and scenario files.

`models/` and `tasks/` live at the repository's top level and are installed as
the packages `socs_mj.models` and `socs_mj.tasks`, so the same lookup works in a
checkout, an editable install and a plain `pip install .`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def _package_dir(package: str) -> Path:
    return Path(str(resources.files(package)))


def tasks_dir() -> Path:
    """Directory holding the bundled scenario TOML files."""
    return _package_dir("socs_mj.tasks")


def models_dir() -> Path:
    """Directory holding the bundled MJCF model files."""
    return _package_dir("socs_mj.models")
