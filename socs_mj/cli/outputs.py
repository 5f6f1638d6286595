"""Writing results so that none is lost or half-made: every output is written under a
temporary name beside its final place and moved there (os.replace, atomic) only once
it is complete.

A command checks each place it will write before it starts working, so a path that
cannot be written costs nothing but one line and exit code 2. A command that fails
leaves what was there before untouched, and removes what it made (a folder it
created for its outputs included).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from socs_mj.cli.errors import InputError

_STAGING_PREFIX = ".socs-"


def _why(error: OSError) -> str:
    return error.strerror or str(error)


class OutputFolder:
    """A folder of outputs written as one set: files are made in a hidden staging folder
    inside it and moved into place together by `commit`."""

    def __init__(self, folder: Path, option: str):
        self.folder, self.option = folder, option
        self.created: list[Path] = []  # folders made for it, outermost first
        self.staging: Path | None = None

    def open(self) -> OutputFolder:
        """Make the folder (and its parents) if needed, and its staging folder in it."""
        if self.folder.exists() and not self.folder.is_dir():
            raise InputError(f"{self.option}: {self.folder} exists and is not a directory")
        try:
            for parent in reversed((self.folder, *self.folder.parents)):
                if not parent.exists():
                    parent.mkdir()
                    self.created.append(parent)
            self.staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=self.folder))
        except OSError as error:
            self.discard()
            raise InputError(
                f"{self.option}: cannot write in {self.folder}: {_why(error)}"
            ) from None
        return self

    def path(self, name: str) -> Path:
        """Where to write output `name` until it is committed."""
        return self.staging / name

    def holds_results(self, names) -> bool:
        """Whether the folder already holds any of the outputs `names` (an earlier run's)."""
        return any((self.folder / name).exists() for name in names)

    def commit(self, subfolder: str | None = None, replaces=()) -> list[Path]:
        """Move every staged file into the folder (or its `subfolder`); their final paths.

        Files named in `replaces` that this set lacks are removed, so the set an earlier
        run left is replaced whole and the folder never mixes two runs' files.
        """
        target = self.folder / subfolder if subfolder else self.folder
        target.mkdir(exist_ok=True)
        placed = []
        for staged in sorted(self.staging.iterdir()):
            os.replace(staged, target / staged.name)
            placed.append(target / staged.name)
        for name in set(replaces) - {path.name for path in placed}:
            with contextlib.suppress(FileNotFoundError):
                (target / name).unlink()
        self.staging.rmdir()
        self.staging = None
        return placed

    def discard(self) -> None:
        """Remove the staging folder, and the folders made for this output if empty."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        for folder in reversed(self.created):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self.created = []


@contextlib.contextmanager
def output_folder(folder: Path, option: str):
    """An open OutputFolder; on any exception out of the block it is discarded."""
    outputs = OutputFolder(folder, option).open()
    try:
        yield outputs
    except BaseException:
        outputs.discard()
        raise
    if outputs.staging is not None:  # the block did not commit: nothing to keep
        outputs.discard()


def output_file(path: Path, option: str, default_name: str) -> Path:
    """The file an option writes: `path`, or `default_name` inside it if it is a folder.

    Checks now that its folder exists and takes a new file, so a bad path fails before
    any work is done.
    """
    target = path / default_name if path.is_dir() else path
    folder = target.parent
    if not folder.is_dir():
        raise InputError(f"{option}: {path}: folder {folder} does not exist")
    probe = _temporary_name(target, default_name)
    try:
        probe.open("xb").close()
        probe.unlink()
    except OSError as error:
        raise InputError(f"{option}: cannot write {target}: {_why(error)}") from None
    return target


@contextlib.contextmanager
def written_atomically(target: Path, default_name: str):
    """A temporary path beside `target` to write to; moved onto `target` if the block
    succeeds, removed if it fails. It keeps the suffix a writer picks its format by."""
    temporary = _temporary_name(target, default_name)
    try:
        yield temporary
        os.replace(temporary, target)
    finally:
        with contextlib.suppress(OSError):
            temporary.unlink()


def _temporary_name(target: Path, default_name: str) -> Path:
    """A hidden name beside `target`, ending in its suffix (or the default's)."""
    suffix = target.suffix or Path(default_name).suffix
    return target.with_name(f"{_STAGING_PREFIX}{os.getpid()}-{target.stem[:100]}{suffix}")
