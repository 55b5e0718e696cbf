"""One way to plug in: named registries of transcriptions, controllers, wind-field types and study
jobs, and the plug-ins that fill them.

A :class:`Registry` maps a name to an entry (a class, a factory, a job) with a one-line help. An
entry is registered either as the object itself (:meth:`Registry.register`, also usable as a
decorator) or as a ``"module:attribute"`` path imported on first use
(:meth:`Registry.register_lazy`), so that listing the names (the command line's choices and its
``--help``) imports nothing heavy.

**Plug-ins.** A plug-in is a Python module that registers entries when it is imported. The
registries load the plug-ins once, on their first lookup:

* the entry points of the group :data:`ENTRY_POINT_GROUP` of the installed distributions (the
  package itself declares its cases there: ``airship_casadi.cases.registrations``), found by
  ``importlib.metadata``;
* the files named in the environment variable :data:`PLUGIN_VARIABLE` (paths separated by
  :data:`os.pathsep`), which child processes inherit (the study workers see the same plug-ins);
* the files given to :func:`load_plugin` (the command line's ``--plugin FILE``).

A plug-in file is imported as the module ``airship_casadi_plugin_<stem>``, the same name in every
process, so the objects it defines pickle by reference: a worker process (a spawned one, a Dask
worker) that unpickles one imports that module from the files of :data:`PLUGIN_VARIABLE` (a
finder on :data:`sys.meta_path` knows them), and fork-started workers have it already.

**Declared entries.** A plug-in that only names entries by their paths need not import the
modules that hold the registries: :func:`declare` keeps the entry under the registry's kind
until that registry is first used (the package's own plug-in declares the study jobs so, and
listing the transcriptions does not import the studies).

Examples
--------
>>> from airship_casadi.registry import Registry
>>> shapes = Registry("shape")
>>> @shapes.register("square", help="four equal sides")
... class Square:
...     pass
>>> shapes.names()
('square',)
>>> shapes.get("square") is Square
True
>>> shapes.get("circle")
Traceback (most recent call last):
...
airship_casadi.errors.InputError: shape must be one of ['square'], got 'circle'
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .errors import InputError

__all__ = [
    "Registry",
    "ENTRY_POINT_GROUP",
    "PLUGIN_VARIABLE",
    "declare",
    "load_plugin",
    "load_plugins",
]

#: The entry-point group of plug-in modules (``[project.entry-points."airship_casadi.plugins"]``).
ENTRY_POINT_GROUP = "airship_casadi.plugins"
#: The environment variable naming plug-in files (separated by ``os.pathsep``).
PLUGIN_VARIABLE = "AIRSHIP_CASADI_PLUGINS"

#: The prefix of the module names of plug-in files.
_PREFIX = "airship_casadi_plugin_"
_loaded = False  # the entry points and the variable's files are loaded once per process
_files: dict[Path, str] = {}  # plug-in file -> its module name
_declared: dict[str, list[tuple[str, str, str]]] = {}  # kind -> (name, path, help), by declare


class _Entry:
    """An entry's help, and the entry or its ``"module:attribute"`` path (imported on first
    use). A plain class: ``dataclasses`` is not imported for it."""

    __slots__ = ("help", "path", "value")

    def __init__(self, help: str, value: Any = None, path: str | None = None) -> None:
        self.help, self.value, self.path = help, value, path


class Registry:
    """Named entries of one kind, filled by the package and by plug-ins.

    Parameters
    ----------
    kind : str
        What the entries are, as the error messages say it (``"transcription"``).
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, _Entry] = {}

    def _take_declared(self) -> None:
        """Register the entries :func:`declare` keeps for this registry's kind."""
        for name, path, help in _declared.pop(self.kind, ()):
            self.register_lazy(name, path, help=help, replace=True)

    def _load(self) -> None:
        load_plugins()
        self._take_declared()

    def _check_new(self, name: str, replace: bool) -> None:
        self._take_declared()  # not the plug-ins: a registry's own module may still be importing
        if not isinstance(name, str) or not name:
            raise InputError(f"a {self.kind} name must be a non-empty string, got {name!r}")
        if name in self._entries and not replace:
            raise InputError(f"a {self.kind} named {name!r} is registered already")

    def register(self, name: str, value: Any = None, *, help: str, replace: bool = False):
        """Register ``value`` as ``name`` with the one-line ``help``; without ``value``, a
        decorator that registers what it decorates (and returns it unchanged).

        Parameters
        ----------
        name : str
            The entry's name (a command-line choice).
        value : object, optional
            The entry.
        help : str
            One line saying what it is (the command line's help).
        replace : bool
            Allow replacing an entry of the same name (default: an
            :class:`~airship_casadi.errors.InputError`).
        """
        self._check_new(name, replace)
        if value is None:

            def decorate(obj):
                self._entries[name] = _Entry(help, obj)
                return obj

            return decorate
        self._entries[name] = _Entry(help, value)
        return value

    def register_lazy(self, name: str, path: str, *, help: str, replace: bool = False) -> None:
        """Register the attribute ``path`` (``"module:attribute"``) as ``name``, imported when it
        is first looked up."""
        self._check_new(name, replace)
        if path.count(":") != 1:
            raise InputError(f"a lazy {self.kind} path must be 'module:attribute', got {path!r}")
        self._entries[name] = _Entry(help, path=path)

    def get(self, name: str) -> Any:
        """The entry ``name``; an :class:`~airship_casadi.errors.InputError` naming the choices
        if there is none."""
        self._load()
        entry = self._entries.get(name) if isinstance(name, str) else None
        if entry is None:
            raise InputError(f"{self.kind} must be one of {list(self.names())}, got {name!r}")
        if entry.path is not None:
            module, attribute = entry.path.split(":")
            entry.value = getattr(importlib.import_module(module), attribute)
            entry.path = None
        return entry.value

    def help(self, name: str) -> str:
        """The one-line help of ``name``."""
        self._load()
        if name not in self._entries:
            self.get(name)  # the error naming the choices
        return self._entries[name].help

    def names(self) -> tuple[str, ...]:
        """The registered names, in the order they were registered."""
        self._load()
        return tuple(self._entries)

    def items(self) -> Iterator[tuple[str, str]]:
        """``(name, help)`` pairs, in the order of :meth:`names`."""
        return iter([(name, self._entries[name].help) for name in self.names()])

    def unregister(self, name: str) -> None:
        """Remove ``name`` (a plug-in's tests clean up with it)."""
        self._take_declared()
        self._entries.pop(name, None)

    def __contains__(self, name: object) -> bool:
        return name in self.names()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, names={list(self._entries)})"


def declare(kind: str, name: str, path: str, *, help: str) -> None:
    """Register ``path`` (``"module:attribute"``) as ``name`` in the registry of ``kind`` when
    that registry is first used, without importing the module that holds it.

    Parameters
    ----------
    kind : str
        The registry's :attr:`Registry.kind` (``"study job"``).
    name, path, help : str
        As :meth:`Registry.register_lazy` takes them; a name the registry holds already is
        replaced (a plug-in declares after the package).

    Examples
    --------
    >>> declare("colour", "red", "builtins:str", help="a warm one")
    >>> colours = Registry("colour")
    >>> colours.names(), colours.help("red")
    (('red',), 'a warm one')
    """
    if path.count(":") != 1:
        raise InputError(f"a lazy {kind} path must be 'module:attribute', got {path!r}")
    _declared.setdefault(kind, []).append((name, path, help))


def _module_name(file: Path) -> str:
    return _PREFIX + "".join(c if c.isalnum() else "_" for c in file.stem)


def _variable_files() -> list[Path]:
    items = os.environ.get(PLUGIN_VARIABLE, "").split(os.pathsep)
    return [Path(item.strip()).expanduser().resolve() for item in items if item.strip()]


def load_plugin(path: str | os.PathLike) -> str:
    """Import the plug-in file ``path`` (once per process) and return its module name.

    The module is named ``airship_casadi_plugin_<stem>`` in :data:`sys.modules`, the same in
    every process, so objects it defines pickle to the study workers (which load the same files
    from :data:`PLUGIN_VARIABLE`). The entry points and the variable's files are loaded first
    (:func:`load_plugins`), so a plug-in comes after the package's own entries and may replace
    one.

    Raises
    ------
    InputError
        If the file does not exist or is not a ``.py`` file, or another plug-in file of the same
        module name is loaded.
    """
    load_plugins()
    file = Path(path).expanduser().resolve()
    if file in _files:
        return _files[file]
    if file.suffix != ".py" or not file.is_file():
        raise InputError(f"plugin must be an existing .py file, got {str(path)!r}")
    name = _module_name(file)
    loaded = sys.modules.get(name)
    if loaded is not None:  # imported already, by the finder while unpickling
        if Path(getattr(loaded, "__file__", "")).resolve() != file:
            raise InputError(
                f"plugin {str(path)!r}: the plug-in {loaded.__file__!r} has its module name "
                f"{name!r}; rename one of the files"
            )
        _files[file] = name
        return name
    from importlib.util import module_from_spec, spec_from_file_location

    spec = spec_from_file_location(name, file)
    module = module_from_spec(spec)
    sys.modules[name] = module
    _files[file] = name
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        del _files[file]
        raise
    return name


def load_plugins(*, entry_points: Callable[..., Any] | None = None) -> None:
    """Load the plug-ins of the entry-point group and of :data:`PLUGIN_VARIABLE`, once per
    process (later calls return at once)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    if entry_points is None:
        from importlib.metadata import entry_points
    for point in entry_points(group=ENTRY_POINT_GROUP):
        point.load()
    for file in _variable_files():
        load_plugin(file)


class _PluginFinder:
    """Finds ``airship_casadi_plugin_<stem>`` among the files of :data:`PLUGIN_VARIABLE` (a
    worker unpickling a plug-in's object imports its module by that name). A meta path finder
    by its ``find_spec`` alone: ``importlib.abc`` (which imports ``importlib.resources``
    and ``tempfile``) is not imported for it."""

    def find_spec(self, name, path=None, target=None):
        if not name.startswith(_PREFIX):
            return None
        for file in _variable_files():
            if _module_name(file) == name and file.is_file():
                from importlib.util import spec_from_file_location

                return spec_from_file_location(name, file)
        return None


if not any(isinstance(f, _PluginFinder) for f in sys.meta_path):
    sys.meta_path.append(_PluginFinder())
