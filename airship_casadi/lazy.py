"""Names of a package loaded from their modules on first use (PEP 562), so that importing the
package imports nothing heavy (the command line's ``--help`` imports neither CasADi nor NumPy).

Examples
--------
>>> import airship_casadi.ocp as ocp
>>> "MultipleShooting" in dir(ocp)
True
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence

__all__ = ["lazy_names"]


def lazy_names(
    package: str, where: Mapping[str, str], names: Sequence[str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    where : mapping
        Public name -> the submodule (relative to ``package``) that defines it.
    names : sequence of str
        The package's ``__all__``.

    Returns
    -------
    (__getattr__, __dir__)
        ``__getattr__(name)`` imports the submodule of ``name`` once and keeps the value in the
        package's namespace; an unknown name is an ``AttributeError`` (the protocol ``hasattr``
        relies on).
    """

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        vars(sys.modules[package])[name] = value  # found once
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__
