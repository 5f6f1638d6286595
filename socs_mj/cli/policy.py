"""Importing an outside policy named on the command line as `module:factory`."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

from socs_mj.cli.errors import InputError
from socs_mj.core.text import error_line


def import_factory(spec: str, where: str):
    """The callable `factory` of `module`, or InputError saying why there is none.

    The current folder is searched first, as `python -m` does, so a policy file
    beside the user's scenario needs no install.
    """
    module_name, colon, attribute = spec.partition(":")
    if not colon or not module_name or not attribute:
        raise InputError(f"{where}: {spec!r} is not MODULE:FACTORY, e.g. my_policy:make")
    cwd = str(Path.cwd())
    if cwd not in sys.path:
        sys.path.insert(0, cwd)
    try:
        module = importlib.import_module(module_name)
    except Exception as error:
        raise InputError(f"{where}: cannot import {module_name!r}: {error_line(error)}") from error
    factory = getattr(module, attribute, None)
    if not callable(factory):
        raise InputError(f"{where}: {module_name!r} has no callable {attribute!r}")
    return factory
