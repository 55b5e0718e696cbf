"""Outputs that are never half-written: one file, or a set of files in a folder.

* :func:`atomic_file` — a context manager that yields a temporary path beside the target; the
  file appears under its name only when the block completes (``os.replace``, atomic on POSIX), so
  an interrupted write leaves the old file (or none) in place, never a truncated one.
  :func:`atomic_files` does the same for several files written together (the cases of one run):
  all of them are put in place, or none.
* :class:`OutputFolder` — a set of files written together (figures, a plan, a study table …).
  The files go into a staging folder beside the target; when the block completes, a manifest
  (``MANIFEST.json``: the files, their sizes and SHA-256, the command that wrote them) is written
  last and the staging folder replaces the old folder. At no time does the target hold a mix of
  two runs: it is the complete old set until the new one is complete, then the complete new
  set. An interrupted run leaves the old folder untouched (the staging folder is removed).
  :func:`read_manifest` checks a folder against its manifest.

Both write beside the target so the final rename stays on one file system.

**Ctrl-C** (:mod:`airship_casadi.interrupts`): an output is put in place only if no interrupt is
pending (:func:`~airship_casadi.interrupts.check` just before the rename), and the renames of a
set and the removal of a staging folder are not cut in two by a SIGINT
(:func:`~airship_casadi.interrupts.deferred`). A process killed outright (SIGKILL, power loss)
cannot clean up: its temporary files and staging folders carry its host and process id in their
names (``.NAME.staging-HOST-PID-RANDOM``), and the next output written to the same target removes
those of processes that no longer run (or, from another host, that are older than
:data:`STALE_AFTER`); an old set that a kill left moved aside is put back.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import socket
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

from . import interrupts
from .errors import InputError

__all__ = [
    "atomic_file",
    "atomic_files",
    "OutputFolder",
    "read_manifest",
    "MANIFEST",
    "STALE_AFTER",
    "write_text",
    "check_output",
]

#: Name of the manifest file of an :class:`OutputFolder` (written last).
MANIFEST = "MANIFEST.json"
#: Age (s) after which a temporary file or staging folder of another host counts as left over.
STALE_AFTER = 7 * 24 * 3600.0

_KINDS = ("tmp", "staging", "old")


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9]", "_", socket.gethostname())[:16] or "host"


def _temp_beside(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}-{_host()}-{os.getpid()}-{uuid.uuid4().hex[:12]}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists, owned by someone else
        return True
    return True


def _remove_stale(path: Path) -> None:
    """Remove the temporary files and staging folders of ``path`` (a target) that a killed
    process left beside it; put back an old set that was moved aside when the target is gone."""
    pattern = re.compile(  # (kind, host, pid); an older release wrote neither host nor pid
        rf"^\.{re.escape(path.name)}\.({'|'.join(_KINDS)})-(?:(.+)-(\d+)-)?[0-9a-f]{{12}}$"
    )
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return
    host = _host()
    for entry in entries:
        found = pattern.match(entry.name)
        if found is None:
            continue
        kind, where, pid = found.group(1), found.group(2), int(found.group(3) or 0)
        if where == host:
            if pid == os.getpid() or _alive(pid):
                continue
        else:
            try:
                if time.time() - entry.lstat().st_mtime < STALE_AFTER:
                    continue
            except OSError:
                continue
        with interrupts.deferred():
            if kind == "old" and not path.exists():
                with contextlib.suppress(OSError):
                    os.replace(entry, path)  # the kill came between the two renames
                continue  # put back, or left as it is when that failed
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    entry.unlink()


def check_output(path: str | Path, folder: bool = False) -> Path:
    """Refuse, before anything is computed, an output path that could not be written: a file
    where a folder is asked for or the reverse, the root, a folder that holds the working
    directory (an :class:`OutputFolder` replaces its target as a whole), or a parent that is a
    file or cannot be written into. Nothing is created.

    Parameters
    ----------
    path : str or Path
        The output file, or with ``folder`` the output folder.
    folder : bool
        Whether ``path`` is to be an output folder.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        Naming the path and what is wrong with it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> here = pathlib.Path(tempfile.mkdtemp())
    >>> check_output(here / "new" / "run.csv").name
    'run.csv'
    >>> check_output(here)
    Traceback (most recent call last):
    ...
    airship_casadi.errors.InputError: output file '...' is a folder: give a file name
    """
    text = str(path)
    if not text.strip():
        raise InputError("the output path is empty")
    path = Path(path)
    try:
        _check_target(path, text, folder)
    except OSError as exc:  # e.g. a name longer than the file system allows
        kind = "folder" if folder else "file"
        raise InputError(f"cannot write the output {kind} {text!r}: {exc.strerror}") from None
    return path


def _check_target(path: Path, text: str, folder: bool) -> None:
    """The checks of :func:`check_output` (may raise ``OSError`` from the file system)."""
    full = Path(os.path.abspath(path))  # normalised without following links
    kind = "folder" if folder else "file"
    if full == Path(full.anchor):
        raise InputError(f"output {kind} {text!r} is the root folder: give a path below it")
    if folder:
        if path.exists() and not path.is_dir():
            raise InputError(f"output folder {text!r} exists and is not a folder")
        cwd = Path(os.path.abspath(os.getcwd()))
        if cwd == full or full in cwd.parents:
            raise InputError(
                f"output folder {text!r} holds the working directory; it is replaced as a whole, "
                "so give a new or a sub-folder"
            )
    elif path.is_dir():
        raise InputError(f"output file {text!r} is a folder: give a file name")
    parent = full.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(
            f"cannot create the folder {str(full.parent)!r}: {str(parent)!r} is a file"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write into the folder {str(parent)!r}: permission denied")


def _writable_parent(path: Path) -> None:
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder {str(parent)!r}: {exc.strerror}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write into the folder {str(parent)!r}: permission denied")


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Write the file ``path`` atomically: ``with atomic_file(p) as tmp: <write tmp>``.

    Parameters
    ----------
    path : str or Path
        The file to write (its folder is created).

    Yields
    ------
    Path
        A temporary path beside ``path``; it is renamed to ``path`` when the block completes
        and deleted when it raises (``KeyboardInterrupt`` included).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "table.csv"
    >>> with atomic_file(target) as tmp:
    ...     _ = tmp.write_text("t,x\\n0,1\\n")
    >>> target.read_text()
    't,x\\n0,1\\n'
    """
    with atomic_files(path) as (tmp,):
        yield tmp


@contextlib.contextmanager
def atomic_files(*paths: str | Path) -> Iterator[tuple[Path, ...]]:
    """Write the files ``paths`` as one unit: ``with atomic_files(a, b) as (ta, tb): ...``.

    Each path gets a temporary path beside it; when the block completes, every file is renamed
    into place (none if an interrupt is pending), without a SIGINT between the renames; when it
    raises, every temporary file is deleted and the old files stay. So the set on disk is the
    whole old one or the whole new one, never a mix — against Ctrl-C and errors; a process killed
    outright between two renames (microseconds) is the one case this cannot cover.

    Parameters
    ----------
    *paths : str or Path
        The files to write (their folders are created); at least one, no two alike.

    Yields
    ------
    tuple of Path
        The temporary paths, in the order of ``paths``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_files(folder / "a.csv", folder / "b.csv") as (ta, tb):
    ...     _ = ta.write_text("1")
    ...     _ = tb.write_text("2")
    >>> sorted(p.name for p in folder.iterdir())
    ['a.csv', 'b.csv']
    """
    targets = [check_output(p) for p in paths]
    if not targets or len({p.resolve() for p in targets}) != len(targets):
        raise InputError(f"atomic_files needs distinct paths, got {[str(p) for p in targets]}")
    for path in targets:
        _writable_parent(path)
        _remove_stale(path)
    temps = tuple(_temp_beside(path, "tmp") for path in targets)
    try:
        yield temps
        missing = [str(p) for p, t in zip(targets, temps) if not t.exists()]
        if missing:
            raise InputError(f"nothing was written to {', '.join(map(repr, missing))}")
        with interrupts.deferred():
            interrupts.check()  # never put a file in place once Ctrl-C was pressed
            for tmp, path in zip(temps, targets):
                os.replace(tmp, path)
            interrupts.ready("commit " + " ".join(str(p) for p in targets))
    except BaseException:
        with interrupts.deferred():
            for tmp in temps:
                tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to the file ``path`` atomically (:func:`atomic_file`); returns the path."""
    with atomic_file(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class OutputFolder:
    """A folder of outputs replaced as a whole: ``with OutputFolder(dir) as out: out / "a.csv"``.

    Inside the block, ``out.path`` (or ``out / name``) is the staging folder: write every file
    there. On success the manifest is written and the staging folder takes the place of
    ``directory``; on any exception (``KeyboardInterrupt`` included) the staging folder is removed
    and ``directory`` is left as it was.

    Parameters
    ----------
    directory : str or Path
        The output folder. If it exists it must be a folder; its old contents are replaced.
    command : str, optional
        What wrote the set (recorded in the manifest), default the program's arguments.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with OutputFolder(target) as out:
    ...     _ = (out / "a.txt").write_text("1")
    >>> sorted(p.name for p in target.iterdir())
    ['MANIFEST.json', 'a.txt']
    >>> read_manifest(target)["files"]["a.txt"]["size"]
    1
    """

    def __init__(self, directory: str | Path, command: str | None = None):
        self.target = check_output(directory, folder=True)
        self.command = command if command is not None else " ".join(sys.argv)
        self.path: Path | None = None

    def __truediv__(self, name: str) -> Path:
        if self.path is None:
            raise InputError("OutputFolder paths exist only inside its with-block")
        return self.path / name

    def __enter__(self) -> OutputFolder:
        _writable_parent(self.target)
        _remove_stale(self.target)
        self.path = _temp_beside(self.target, "staging")
        try:  # a Ctrl-C while the folder is made waits for it, then removes it: no __exit__ yet
            with interrupts.deferred():
                self.path.mkdir()
        except BaseException:
            shutil.rmtree(self.path, ignore_errors=True)
            raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        staging, self.path = self.path, None
        if exc_type is not None:
            with interrupts.deferred():
                shutil.rmtree(staging, ignore_errors=True)
            return
        old = None
        try:
            files = {
                str(p.relative_to(staging)): {"size": p.stat().st_size, "sha256": _sha256(p)}
                for p in sorted(staging.rglob("*"))
                if p.is_file()
            }
            manifest = {"complete": True, "command": self.command, "files": files}
            (staging / MANIFEST).write_text(json.dumps(manifest, indent=1))
            with interrupts.deferred():
                interrupts.check()  # never put the set in place once Ctrl-C was pressed
                old = _temp_beside(self.target, "old") if self.target.exists() else None
                if old is not None:
                    os.replace(self.target, old)
                try:
                    os.replace(staging, self.target)
                except BaseException:
                    if old is not None:
                        os.replace(old, self.target)  # put the old set back
                    old = None
                    raise
                interrupts.ready(f"commit {self.target}")
        except BaseException:
            with interrupts.deferred():
                shutil.rmtree(staging, ignore_errors=True)
            raise
        finally:
            if old is not None:
                with interrupts.deferred():
                    shutil.rmtree(old, ignore_errors=True)


def read_manifest(directory: str | Path) -> dict:
    """The manifest of an :class:`OutputFolder`, after checking that every file it lists is there
    with its recorded size and SHA-256.

    Parameters
    ----------
    directory : str or Path
        The output folder.

    Returns
    -------
    dict
        ``complete``, ``command`` and ``files`` (name -> size, sha256).

    Raises
    ------
    InputError
        If the folder has no manifest or a file does not match it.
    """
    directory = Path(directory)
    try:
        manifest = json.loads((directory / MANIFEST).read_text())
    except (OSError, ValueError):
        raise InputError(
            f"{str(directory)!r} has no readable {MANIFEST}: not a complete output set"
        ) from None
    for name, info in manifest.get("files", {}).items():
        p = directory / name
        if not p.is_file() or p.stat().st_size != info["size"] or _sha256(p) != info["sha256"]:
            raise InputError(f"{str(p)!r} does not match {MANIFEST}: the set is not one run's")
    return manifest
