"""Linearisation of the airship dynamics: A = ∂f/∂x, B = ∂f/∂u, E = ∂f/∂wind.

The Jacobians are CasADi's, of the very expression ``model.f`` holds, built once per
:class:`Linearizer` and evaluated for many operating points at once through ``Function.map``.
Operating points are trims (:func:`linearize_trims`) or samples of a trajectory (arrays
``t, X, U, W``: :meth:`Linearizer.along`; a simulator ``Trajectory``:
:meth:`Linearizer.along_trajectory`). A trajectory sample is not an equilibrium; the state
derivative there is kept as ``xdot0`` so that ``δẋ = A δx + B δu + E δw`` and ``ẋ ≈ xdot0 + …`` are
both available.

**In a wind field** (``Linearizer(model, wind=field)``) the wind input is the field's at each
point's state and time (:func:`~airship_casadi.wind_input.wind_input`). It depends on the state
through the position and, by ``dW/dt = ∂W/∂t + G V_g``, the velocity, so the state matrix of the
flight in the field is the total derivative

    A = ∂f/∂x + ∂f/∂wind · ∂wind/∂x

(CasADi's AD of ``f(x, u, wind(x, t))``): a climb in a shear feels the wind change with
altitude. ``B`` is ``∂f/∂u`` and ``E`` the response to the wind input itself, ``∂f/∂wind``. A
field that does not depend on position (a time profile) has ``∂wind/∂x = 0``: its points are
linearised by the plain route with the field's wind input, bit for bit as passing ``W``.

:class:`LinearModel` holds N linearisations (arrays with a leading axis N), with names, units and
the operating points; it drops states for reduced models, exports NPZ / MATLAB ``.mat`` / JSON
and loads them back, and converts to a python-control ``StateSpace`` (optional extra ``control``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np

from .array_files import load_arrays, save_arrays
from .batch import BatchEvaluator
from .codegen import compiled
from .errors import InputError, StateError
from .layout import state_group, state_layout, unit
from .model import AirshipModel
from .settings import CodegenLike, CodegenOptions
from .wind.fields import WindField, as_field
from .wind_input import evaluate_wind_input, field_dynamics, wind_input

__all__ = ["Linearizer", "LinearModel", "linearize_trims", "EXPORT_FORMATS"]

EXPORT_FORMATS = (".npz", ".mat", ".json")
#: The arrays of a :class:`LinearModel` file (``t`` and ``fuel_fraction`` when the points have
#: them).
_ARRAY_NAMES = ("A", "B", "E", "x0", "u0", "w0", "xdot0", "t", "fuel_fraction")


@dataclass(frozen=True)
class LinearModel:
    """N linearisations ``δẋ = A δx + B δu + E δw`` (SI units, radians; body axes/NED as the model).

    Arrays: ``A (N, nx, nx)``, ``B (N, nx, nu)``, ``E (N, nx, nw)``, operating points
    ``x0 (N, nx)``, ``u0 (N, nu)``, ``w0 (N, nw)``, ``xdot0 (N, nx)`` (f at the point, zero at an
    equilibrium), optional ``t (N,)`` (s) and ``fuel_fraction (N,)``.

    Parameters
    ----------
    A, B, E : numpy.ndarray
        ``∂f/∂x``, ``∂f/∂u``, ``∂f/∂wind`` at each point (shapes above).
    x0, u0, w0, xdot0 : numpy.ndarray
        Operating points and the state derivative there (shapes above).
    state_names, control_names, wind_names : tuple of str
        Names of the rows/columns (units from :func:`~airship_casadi.layout.unit`).
    t : numpy.ndarray or None
        Time of each point (s), for points along a trajectory.
    fuel_fraction : numpy.ndarray or None
        Total fuel over total capacity at each point.
    description : str
        Free-form label (``"trim points"``, ``"trajectory thrust / Normal"`` …).
    dropped : dict
        States removed by :meth:`reduce`: name -> their operating values over N.
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    w0: np.ndarray
    xdot0: np.ndarray
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    wind_names: tuple[str, ...]
    t: np.ndarray | None = None
    fuel_fraction: np.ndarray | None = None
    description: str = ""
    dropped: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return self.A.shape[0]

    def __getitem__(self, i) -> LinearModel:
        """The linearisation(s) at index/slice ``i`` (always with a leading axis)."""
        idx = np.atleast_1d(np.arange(len(self))[i])

        def pick(a):
            return None if a is None else a[idx]

        return replace(
            self,
            A=self.A[idx],
            B=self.B[idx],
            E=self.E[idx],
            x0=self.x0[idx],
            u0=self.u0[idx],
            w0=self.w0[idx],
            xdot0=self.xdot0[idx],
            t=pick(self.t),
            fuel_fraction=pick(self.fuel_fraction),
        )

    @property
    def units(self) -> dict[str, str]:
        """SI unit of every state, control and wind channel."""
        return {n: unit(n) for n in self.state_names + self.control_names + self.wind_names}

    # ------------------------------------------------------------------ reduced models
    def reduce(self, drop: Iterable[str] = ("position", "heading", "mass")) -> LinearModel:
        """Remove the states ``drop``: state groups of :mod:`airship_casadi.layout` (``position``
        (x, y, z), ``heading`` (psi), ``fuel`` (all m_fuel_j), ``air`` (all m_air_b), ``mass``
        (both), ``lateral`` …) or state names. Rows
        and columns go; the dropped states are held at the operating point (exact for position,
        and for heading without wind, since f does not depend on them) and their values are kept
        in ``dropped`` (name -> array over N)."""
        groups = state_layout(1).groups
        names: list[str] = []
        for d in drop:
            if d in groups:
                names += list(state_group(d, self.state_names))
            elif d in self.state_names:
                names.append(d)
            else:
                raise InputError(
                    f"cannot drop {d!r}: use groups {sorted(groups)} "
                    f"or states {list(self.state_names)}"
                )
        keep = [i for i, n in enumerate(self.state_names) if n not in names]
        gone = {n: self.x0[:, i] for i, n in enumerate(self.state_names) if n in names}
        return replace(
            self,
            A=self.A[:, keep][:, :, keep],
            B=self.B[:, keep],
            E=self.E[:, keep],
            x0=self.x0[:, keep],
            xdot0=self.xdot0[:, keep],
            state_names=tuple(self.state_names[i] for i in keep),
            dropped={**self.dropped, **gone},
        )

    # ------------------------------------------------------------------ python-control
    def to_statespace(self, i: int = 0):
        """python-control ``StateSpace`` (A, [B E], C = I, D = 0) of linearisation ``i``: inputs are
        the controls then the wind channels, outputs the states (names kept)."""
        try:
            import control
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError(
                "to_statespace needs python-control: pip install 'airship_casadi[control]'"
            ) from None
        nx = len(self.state_names)
        return control.ss(
            self.A[i],
            np.hstack([self.B[i], self.E[i]]),
            np.eye(nx),
            np.zeros((nx, len(self.control_names) + len(self.wind_names))),
            states=list(self.state_names),
            inputs=list(self.control_names + self.wind_names),
            outputs=list(self.state_names),
        )

    # ------------------------------------------------------------------ export / import
    def _arrays(self) -> dict:
        data = {
            "A": self.A,
            "B": self.B,
            "E": self.E,
            "x0": self.x0,
            "u0": self.u0,
            "w0": self.w0,
            "xdot0": self.xdot0,
        }
        if self.t is not None:
            data["t"] = self.t
        if self.fuel_fraction is not None:
            data["fuel_fraction"] = self.fuel_fraction
        return data

    def _meta(self) -> dict:
        u = self.units
        return {
            "state_names": list(self.state_names),
            "control_names": list(self.control_names),
            "wind_names": list(self.wind_names),
            "state_units": [u[n] for n in self.state_names],
            "control_units": [u[n] for n in self.control_names],
            "wind_units": [u[n] for n in self.wind_names],
            "description": self.description,
            "dropped": {k: np.asarray(v).tolist() for k, v in self.dropped.items()},
            "layout": "A[k] = df/dx at point k (N, nx, nx); B (N, nx, nu); E (N, nx, nw); SI "
            "units, rad",
        }

    def save(self, path: str | Path) -> Path:
        """Write to ``path``, a ``.npz``, ``.mat`` (MATLAB, scipy.io) or ``.json`` file chosen by
        the suffix; every format holds the matrices, the names, the units and the operating points.
        Returns the path."""
        meta = self._meta()
        mat_extra = {}
        for key in ("state", "control", "wind"):
            mat_extra[f"{key}_names"] = np.array(meta[f"{key}_names"], dtype=object)
            mat_extra[f"{key}_units"] = np.array(meta[f"{key}_units"], dtype=object)
        return save_arrays(
            path, self._arrays(), meta, EXPORT_FORMATS, "export", mat_extra, InputError
        )

    @classmethod
    def load(cls, path: str | Path) -> LinearModel:
        """Read the file ``path`` written by :meth:`save` (format by suffix); a file that cannot
        be read as one raises :class:`~airship_casadi.errors.InputError` naming it."""
        path = Path(path)
        arrays, meta = load_arrays(path, _ARRAY_NAMES, EXPORT_FORMATS, "linearisations", InputError)
        if path.suffix.lower() == ".mat":  # scipy.io returns every array at least 2-D
            n = len(meta["state_names"])
            N = arrays["x0"].reshape(-1, n).shape[0]
            shapes = {"A": (N, n, -1), "B": (N, n, -1), "E": (N, n, -1), "t": (N,)}
            shapes["fuel_fraction"] = (N,)
            arrays = {k: v.reshape(shapes.get(k, (N, -1))) for k, v in arrays.items()}
        arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
        return cls(
            state_names=tuple(meta["state_names"]),
            control_names=tuple(meta["control_names"]),
            wind_names=tuple(meta["wind_names"]),
            description=meta.get("description", ""),
            dropped={k: np.asarray(v) for k, v in meta.get("dropped", {}).items()},
            t=arrays.pop("t", None),
            fuel_fraction=arrays.pop("fuel_fraction", None),
            **arrays,
        )


class Linearizer:
    """A, B, E of ``model.f`` as one CasADi Function (built once), batched with ``Function.map``.

    The model decides what is linearised: the time-varying model (default choice of the
    callers) has fuel-mass states with ``ṁ = -burn_rate |T|``; the frozen one has ṁ = 0.

    The points are evaluated through :class:`~airship_casadi.batch.BatchEvaluator` (``Function.map``
    called with zero-copy NumPy buffers), optionally on compiled C code.

    Parameters
    ----------
    model : AirshipModel
        The model whose ``f`` is differentiated.
    codegen : CodegenOptions, bool or "auto"
        Compile the Jacobians (:class:`~airship_casadi.settings.CodegenOptions`; default off);
        compiled on first use, cached on disk (:mod:`airship_casadi.codegen`).
    wind : WindField, WindProfile or None
        A wind field (or anything :func:`~airship_casadi.wind.fields.as_field` takes) whose
        wind input the points meet at their states (module docstring, "In a wind field"); then
        :meth:`at` takes times ``t`` instead of ``W``. None: ``W`` given per point.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams, Linearizer, Trimmer
    >>> params = AirshipParams.as500()
    >>> trim = Trimmer(params).steady_state({"T_main": 20.0}, fuel_fraction=0.5)
    >>> lm = Linearizer(AirshipModel(params, time_varying_mass=False)).at(trim.x, trim.u)
    >>> lm.A.shape, lm.B.shape
    ((1, 13, 13), (1, 13, 5))
    >>> red = lm.reduce(("position", "heading", "fuel"))
    >>> bool(np.linalg.eigvals(red.A[0]).real.max() < 0)  # stable
    True

    In a boundary layer the wind changes with height, and so does the flight:

    >>> from airship_casadi.wind.fields import BoundaryLayer
    >>> model = AirshipModel(params)
    >>> x = trim.x.copy()
    >>> x[model.index("z")] = -40.0  # 40 m up
    >>> lm = Linearizer(model, wind=BoundaryLayer(4.0)).at(x, trim.u)
    >>> bool(lm.A[0, model.index("u"), model.index("z")] != 0)  # du/dt depends on z
    True
    """

    def __init__(self, model: AirshipModel, codegen: CodegenLike = False, wind=None):
        if not isinstance(model, AirshipModel):
            raise TypeError(f"Linearizer needs an AirshipModel, got {type(model).__name__}")
        self.codegen = CodegenOptions.of(codegen)
        self.model = model
        self.jacobians = model.jacobians
        #: the wind field of the points (None: ``W`` per point)
        self.field: WindField | None = None if wind is None else as_field(wind)
        self._spatial = self.field is not None and not self.field.uniform
        self._evaluator: BatchEvaluator | None = None  # built on first use (compiling takes time)

    def _field_function(self) -> ca.Function:
        """``(x, u, t, p) -> xdot, A, B, E, wind`` of ``f(x, u, wind(x, t))`` in the field."""
        m, wind = self.model, self.field
        x, u, t = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu), ca.SX.sym("t")
        p = ca.SX.sym("p", wind.params().size)
        xdot = field_dynamics(m, wind)(x, u, t, t, p)
        w = wind_input(m, wind)(x, t, t, p)
        _, _, _, E = m.jacobians(x, u, w)
        return ca.Function(
            "field_linearization",
            [x, u, t, p],
            [xdot, ca.jacobian(xdot, x), ca.jacobian(xdot, u), E, w],
            ["x", "u", "t", "p"],
            ["xdot", "A", "B", "E", "wind"],
        )

    def _evaluate(self, X: np.ndarray, U: np.ndarray, W: np.ndarray) -> list[np.ndarray]:
        if self._evaluator is None:
            self._evaluator = BatchEvaluator(compiled(self.jacobians, self.codegen))
        return self._evaluator(X, U, W)

    def _evaluate_in_field(self, X, U, times) -> list[np.ndarray]:
        if self._evaluator is None:
            self._evaluator = BatchEvaluator(compiled(self._field_function(), self.codegen))
        return self._evaluator(X, U, times[:, None], self.field.params())

    def at(self, X, U, W=None, t=None, fuel_fraction=None, description: str = "") -> LinearModel:
        """Linearise at N points: ``X (N, nx)``, ``U (N, nu)``, ``W (N, nw)`` (None: no wind);
        single vectors count as N = 1. SI units, radians.

        ``t`` (N times, s) and ``fuel_fraction`` (N values) are optional labels of the points, and
        ``description`` a free-form label; all are stored in the returned :class:`LinearModel`.
        With the linearizer's ``wind`` field, ``W`` must be None (the field gives it, at the
        states and the times ``t``, default 0 s)."""
        m = self.model
        X = np.atleast_2d(np.asarray(X, dtype=float))
        N = X.shape[0]
        U = self._rows(U, N, m.nu, "U")
        if X.shape[1] != m.nx:
            raise StateError(f"X must have {m.nx} columns {list(m.state_names)}, got {X.shape[1]}")
        if t is not None and np.size(t) == 1:
            t = np.full(N, float(np.ravel(t)[0]))
        times = np.zeros(N) if t is None else self._vector(t, N, "t")
        if self.field is not None and W is not None:
            raise InputError("W: this Linearizer takes the wind from its field; pass t")
        for name, arr in (("X", X), ("U", U), ("t", times)):
            if not np.all(np.isfinite(arr)):
                raise (StateError if name == "X" else InputError)(f"{name} must be finite")
        if self._spatial:
            xdot, A, B, E, W = self._evaluate_in_field(X, U, times)
            A, B, E = (a.reshape(N, m.nx, -1) for a in (A, B, E))
        else:
            if self.field is not None:  # position-independent: the plain route, W from it
                W = evaluate_wind_input(m, self.field, X, times)
            W = self._rows(np.zeros(m.nw) if W is None else W, N, m.nw, "W")
            if not np.all(np.isfinite(W)):
                raise InputError("W must be finite")
            xdot, A, B, E = self._evaluate(X, U, W)

        def opt(a, name):
            return None if a is None else self._vector(a, N, name)

        return LinearModel(
            A=A,
            B=B,
            E=E,
            x0=X,
            u0=U,
            w0=W,
            xdot0=xdot,
            state_names=m.state_names,
            control_names=m.control_names,
            wind_names=m.wind_names,
            t=opt(t, "t"),
            fuel_fraction=opt(fuel_fraction, "fuel_fraction"),
            description=description,
        )

    def along(self, t, X, U, W=None, description: str = "trajectory") -> LinearModel:
        """Linearise along a trajectory sampled at times ``t (N,)`` (s), with ``X (N, nx)``,
        ``U (N, nu)`` and optionally ``W (N, nw)``; the fuel fraction of each sample is recorded and
        ``description`` labels the result. Returns a :class:`LinearModel`."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        cap = self.model.params.capacities()
        fuel = self.model.layout.state.slice("fuel")
        ff = X[:, fuel].sum(axis=1) / cap.sum() if X.shape[1] == self.model.nx else None
        return self.at(X, U, W, t=t, fuel_fraction=ff, description=description)

    def along_trajectory(self, traj, every: int = 1) -> LinearModel:
        """Linearise along ``traj``, a simulator :class:`~airship_casadi.trajectory.Trajectory` (its
        state, control and wind channels), at every ``every``-th sample. Returns a
        :class:`LinearModel`."""
        if int(every) != every or every < 1:
            raise InputError(f"every must be an integer >= 1, got {every}")
        m = self.model
        missing = [n for n in m.state_names + m.control_names + m.wind_names if n not in traj.names]
        if missing:
            raise InputError(f"trajectory lacks channel(s) {missing} of this model")
        k = slice(None, None, int(every))
        label = " / ".join(str(traj.meta[key]) for key in ("scenario", "case") if key in traj.meta)
        return self.along(
            traj.t[k],
            traj.matrix(m.state_names)[k],
            traj.matrix(m.control_names)[k],
            traj.matrix(m.wind_names)[k],
            description=f"trajectory {label}".strip(),
        )

    @staticmethod
    def _rows(a, N: int, n: int, name: str) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        a = np.broadcast_to(a, (N, n)) if a.ndim == 1 and a.size == n else np.atleast_2d(a)
        if a.shape != (N, n):
            raise InputError(f"{name} must have shape ({N}, {n}) or ({n},), got {a.shape}")
        return np.array(a)

    @staticmethod
    def _vector(a, N: int, name: str) -> np.ndarray:
        a = np.asarray(a, dtype=float).ravel()
        if a.size != N:
            raise InputError(f"{name} must have {N} entries (one per point), got {a.size}")
        return a


def linearize_trims(results: Sequence, linearizer: Linearizer) -> LinearModel:
    """Linearise at the trims ``results`` (``TrimResult`` objects, e.g. ``sweep(...).results``) with
    ``linearizer`` (its model decides: the time-varying one is the plant a simulation integrates,
    the frozen one the model the trims solve; with a ``wind`` field, the trims' wind is the
    field's at their states, at 0 s)."""
    results = list(results)
    if not results:
        raise InputError("linearize_trims needs at least one trim result")
    X = np.array([r.x for r in results])
    U = np.array([r.u for r in results])
    fuel = [r.fuel_fraction for r in results]
    if linearizer.field is not None:
        return linearizer.at(X, U, fuel_fraction=fuel, description="trim points in a wind field")
    wl = linearizer.model.layout.wind
    W = np.array(
        [
            wl.vector(
                {
                    **dict(zip(wl.group("velocity"), r.spec.wind)),
                    **dict(zip(wl.group("gradient"), np.ravel(r.spec.wind_gradient))),
                }
            )
            for r in results
        ]
    )
    return linearizer.at(X, U, W, fuel_fraction=fuel, description="trim points")
