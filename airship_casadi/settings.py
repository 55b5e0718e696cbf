"""The two settings objects of the package: how to integrate, and whether to compile.

Every consumer takes them by these names, with these defaults, so a switch means the same
thing everywhere:

* :class:`IntegratorOptions` — the simulator's integrator (``Simulator``, ``simulate``, the
  scenarios, the OCP replay): CVODES with ``rtol = atol = 1e-9`` by default, or fixed-step RK4.
* :class:`CodegenOptions` — C code generation of the CasADi Functions (``Simulator``,
  ``Trimmer``, ``Linearizer``, ``BatchDynamics``, the OCP): off by default.

Both are frozen (hashable) dataclasses, validated on construction. Where a consumer takes
``codegen=``, the shorthands ``False``, ``True`` and ``"auto"`` stand for
``CodegenOptions(enabled=...)``; ``integrator=`` also takes a mapping of its fields.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .errors import InputError

__all__ = [
    "IntegratorOptions",
    "rk4_step",
    "CodegenOptions",
    "METHODS",
    "DEFAULT_FLAGS",
    "CodegenLike",
    "IntegratorLike",
]

#: Integration methods of :class:`IntegratorOptions`.
METHODS: tuple[str, ...] = ("cvodes", "rk4")
#: Compiler flags of :class:`CodegenOptions` (-O1, chosen by measurement: see ``codegen``).
DEFAULT_FLAGS: tuple[str, ...] = ("-O1",)


@dataclass(frozen=True)
class IntegratorOptions:
    """How the simulator integrates (validated; hashable, so they key the integrator caches).

    Parameters
    ----------
    method : str
        ``"cvodes"`` (variable-step BDF) or ``"rk4"`` (fixed steps).
    rtol, atol : float
        CVODES relative and absolute tolerances (> 0; states in SI units, rad).
    max_steps : int
        Steps allowed per output time (>= 1): CVODES's, and the RK4 steps an output interval is
        split into (a smaller ``rk4_max_step`` than that allows is refused before the run).
    rk4_max_step : float
        Largest fixed RK4 step (s, > 0); each output interval is split evenly.

    Examples
    --------
    >>> IntegratorOptions(method="rk4", rk4_max_step=0.05).describe()
    'fixed-step RK4 with steps <= 0.05 s'
    """

    method: str = "cvodes"
    rtol: float = 1e-9
    atol: float = 1e-9
    max_steps: int = 100_000
    rk4_max_step: float = 0.1

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"method must be one of {list(METHODS)}, got {self.method!r}")
        for name in ("rtol", "atol", "rk4_max_step"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (
                isinstance(v, (int, float)) and math.isfinite(v) and v > 0
            ):
                raise InputError(f"{name} must be a finite number > 0, got {v!r}")
        steps = self.max_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise InputError(f"max_steps must be an integer >= 1, got {steps!r}")

    @classmethod
    def of(cls, value: IntegratorLike) -> IntegratorOptions:
        """``value`` as options: ``None`` (the defaults), an :class:`IntegratorOptions`, or a
        mapping of its fields."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, Mapping):
            unknown = sorted(set(value) - set(cls.__dataclass_fields__))
            if unknown:
                raise InputError(
                    f"unknown integrator option(s) {unknown}; options are "
                    f"{list(cls.__dataclass_fields__)}"
                )
            return cls(**value)
        raise InputError(
            f"integrator must be an IntegratorOptions, a mapping of its fields or None, "
            f"got {type(value).__name__}"
        )

    def describe(self) -> str:
        """One line naming the method and its settings, for messages and ``Trajectory.meta``."""
        if self.method == "cvodes":
            return (
                f"CVODES (BDF) with rtol={self.rtol:g}, atol={self.atol:g}, "
                f"max_steps={self.max_steps}"
            )
        return f"fixed-step RK4 with steps <= {self.rk4_max_step:g} s"


@dataclass(frozen=True)
class CodegenOptions:
    """Whether and how the CasADi Functions are compiled to C (see :mod:`airship_casadi.codegen`).

    Parameters
    ----------
    enabled : bool or "auto"
        ``False`` (default: CasADi's SX/MX virtual machine), ``True`` (compile, or raise
        :class:`~airship_casadi.errors.CompilationError`) or ``"auto"`` (compile when a C
        compiler works, else fall back with one warning).
    cache_dir : str or Path or None
        Directory of the compiled libraries; ``None``: ``$AIRSHIP_CASADI_CACHE`` or the user
        cache directory (:func:`airship_casadi.codegen.default_cache_dir`).
    flags : tuple of str
        Compiler flags (part of the cache key), default :data:`DEFAULT_FLAGS`.
    compiler : str or None
        C compiler command or path; ``None``: ``$CC``, else the first of cc, gcc, clang.
    verbose : bool
        Print one line to stderr whenever a library is compiled.

    Examples
    --------
    >>> CodegenOptions.of("auto").enabled
    'auto'
    >>> CodegenOptions.of(False) == CodegenOptions()
    True
    """

    enabled: bool | Literal["auto"] = False
    cache_dir: str | Path | None = None
    flags: tuple[str, ...] = DEFAULT_FLAGS
    compiler: str | None = None
    verbose: bool = True

    def __post_init__(self) -> None:
        e = self.enabled
        if not (e is True or e is False or (isinstance(e, str) and e == "auto")):
            raise InputError(f"codegen must be True, False or 'auto', got {e!r}")
        if self.cache_dir is not None and not isinstance(self.cache_dir, (str, Path)):
            raise InputError(f"cache_dir must be a path or None, got {self.cache_dir!r}")
        object.__setattr__(self, "flags", tuple(str(f) for f in self.flags))

    @classmethod
    def of(cls, value: CodegenLike) -> CodegenOptions:
        """``value`` as options: a :class:`CodegenOptions`, or the shorthand ``False``, ``True``,
        ``"auto"`` for ``CodegenOptions(enabled=value)``."""
        if isinstance(value, cls):
            return value
        return cls(enabled=value)  # type: ignore[arg-type]

    @property
    def on(self) -> bool:
        """Whether compiling is asked for (``True`` or ``"auto"``)."""
        return self.enabled is not False


#: What a ``codegen=`` argument accepts.
CodegenLike = CodegenOptions | bool | str
#: What an ``integrator=`` argument accepts.
IntegratorLike = IntegratorOptions | Mapping[str, Any] | None


def rk4_step(f, x, h):
    """One classical RK4 step of ``ẋ = f(x, s)`` over ``h``: the state after the step.

    The one RK4 formula of the package (the simulator's ``"rk4"`` method, multiple shooting,
    identification, the exported plant). ``s`` is the fraction of the step at which ``f`` is
    evaluated (0, 1/2 or 1), for right-hand sides that depend on the time or the wind there.

    Parameters
    ----------
    f : callable
        ``f(x, s)``, the state derivative (same type as ``x``).
    x : float, numpy.ndarray or CasADi expression
        The state at the start of the step.
    h : float or CasADi expression
        The step (s).

    Returns
    -------
    Same type as ``x``
        The state at the end of the step.

    Examples
    --------
    >>> rk4_step(lambda x, s: -x, 1.0, 0.1)  # exp(-0.1) = 0.904837418...
    0.9048375
    """
    k1 = f(x, 0.0)
    k2 = f(x + h / 2 * k1, 0.5)
    k3 = f(x + h / 2 * k2, 0.5)
    k4 = f(x + h * k3, 1.0)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
