"""Importing an outside policy named on the command line as `module:factory`."""

from __future__ import annotations

import sys
from pathlib import Path

from socs_mj.cli.errors import InputError


def import_factory(spec: str, where: str):
    """The callable `factory` of `module`, or InputError saying why there is none.

    The current folder is searched first, as `python -m` does, so a policy file
    beside the user's scenario needs no install.
    """
    from socs_mj.env.policies import factory_named

    cwd = str(Path.cwd())
    if cwd not in sys.path:
        sys.path.insert(0, cwd)
    try:
        return factory_named(spec)
    except ValueError as error:
        raise InputError(f"{where}: {error}") from error
