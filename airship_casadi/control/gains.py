"""Gain schedules: LQR gains and trim feedforward over fuel fraction, interpolated and exported.

A :class:`GainSchedule` holds, at n fuel fractions f_i, the gain K_i, the operating point (the
linear states' trim values x_op and the free controls' trim values u_op), the frozen-fuel
linearisation (A, B) and its zero-order-hold discretisation augmented with the error integrals
(Phi, Gamma). The control law, at every sample ``t_k = k ts``::

    f   = total fuel / total capacity                (measured)
    dx  = x_lin - x_op(f),   the z entry relative to the altitude reference: z + h_ref(t_k)
    e_k = [y_i - r_i(t_k)]   the held channels y_i and their references r_i(t) = r_i0 + rate_i t
    u   = u_op(f) - K(f) [dx; xi_k]
    xi_{k+1} = xi_k + ts e_k        (not integrated on a sample whose command was limited)

K(f), x_op(f) and u_op(f) are interpolated linearly in f between the schedule's points and held
beyond them. A schedule of one point is a fixed gain.

:meth:`GainSchedule.save` writes NPZ, MATLAB ``.mat`` or JSON (the arrays, the names, the units,
the reference and the law above), so the schedule can be loaded into another autopilot;
:meth:`GainSchedule.load` reads every format back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..array_files import load_arrays, save_arrays
from ..errors import InputError
from ..layout import unit

__all__ = ["GainSchedule", "SCHEDULE_FORMATS", "CONTROL_LAW"]

#: Export formats, by file suffix.
SCHEDULE_FORMATS = (".npz", ".mat", ".json")
#: The control law of a schedule, as written into its exports.
CONTROL_LAW = (
    "f = total fuel / capacity; dx = x_lin - x_op(f) with dz = z + h_ref(t); "
    "e = [y - r(t) for each output]: y the output's channel (a state, altitude = -z or airspeed = "
    "|v|), r(t) = value + rate * t from reference['outputs'][output] = [channel, value, rate]; "
    "u = u_op(f) - K(f) @ [dx; xi]; xi += ts * e after each sample whose command was not limited; "
    "K, x_op, u_op linear in f, held beyond the grid; h_ref(t) = value + rate * t from "
    "reference['altitude'] = [value, rate]; SI units, rad"
)
_ARRAYS = ("fuel_fraction", "K", "x_op", "u_op", "A", "B", "Phi", "Gamma")


@dataclass(frozen=True)
class GainSchedule:
    """Gains and trim feedforward at ``n`` fuel fractions (SI units, rad; see the module doc).

    Parameters
    ----------
    fuel_fraction : numpy.ndarray
        The fuel fractions f_i, ``(n,)``, distinct.
    K : numpy.ndarray
        Gains ``(n, n_free, n_lin + n_int)``.
    x_op : numpy.ndarray
        Trim values of the linear states ``(n, n_lin)`` (z entry 0: on the reference path).
    u_op : numpy.ndarray
        Trim values of the free controls ``(n, n_free)``.
    A, B : numpy.ndarray
        Frozen-fuel linearisation at each point, ``(n, n_lin, n_lin)`` and ``(n, n_lin, n_free)``.
    Phi, Gamma : numpy.ndarray
        Its discretisation with the integrals, ``(n, n_aug, n_aug)`` and ``(n, n_aug, n_free)``.
    states : tuple of str
        The linear states.
    outputs : tuple of str
        The integrated errors (channel names of the task).
    controls : tuple of str
        The free controls.
    ts : float
        Sample time the gains are designed for (s).
    reference : dict
        ``outputs``: per integrated error ``[channel, value, rate]`` of its reference
        ``value + rate * t`` (SI, rad); ``altitude``: ``[value, rate]`` of the altitude reference
        (m, m/s).
    weights : dict
        The design's weights (documentation only).
    description : str
        Free-form label.
    """

    fuel_fraction: np.ndarray
    K: np.ndarray
    x_op: np.ndarray
    u_op: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Phi: np.ndarray
    Gamma: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    controls: tuple[str, ...]
    ts: float
    reference: dict
    weights: dict = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        arrays = {n: np.asarray(getattr(self, n), dtype=float) for n in _ARRAYS}
        n = arrays["fuel_fraction"].size
        nl, ni, nf = len(self.states), len(self.outputs), len(self.controls)
        shapes = {
            "fuel_fraction": (n,),
            "K": (n, nf, nl + ni),
            "x_op": (n, nl),
            "u_op": (n, nf),
            "A": (n, nl, nl),
            "B": (n, nl, nf),
            "Phi": (n, nl + ni, nl + ni),
            "Gamma": (n, nl + ni, nf),
        }
        for name, shape in shapes.items():
            arr = arrays[name].reshape(shape) if arrays[name].size == np.prod(shape) else None
            if arr is None:
                raise InputError(
                    f"gain schedule {name} must have shape {shape}, got {arrays[name].shape}"
                )
            object.__setattr__(self, name, arr)
        if n < 1 or len(set(self.fuel_fraction.tolist())) != n:
            raise InputError("a gain schedule needs distinct fuel fractions (at least one)")
        refs = self.reference.get("outputs", {}) if isinstance(self.reference, dict) else {}
        missing = sorted(set(self.outputs) - set(refs))
        if missing or "altitude" not in self.reference:
            raise InputError(
                f"a gain schedule's reference needs 'outputs' for {list(self.outputs)} and "
                f"'altitude'; missing {missing or ['altitude']}"
            )
        for attr in ("states", "outputs", "controls"):
            object.__setattr__(self, attr, tuple(getattr(self, attr)))

    def __len__(self) -> int:
        return self.fuel_fraction.size

    # ------------------------------------------------------------------ the law
    def at(self, fuel_fraction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(K, x_op, u_op)`` at ``fuel_fraction``, linear between the points, held beyond."""
        order = np.argsort(self.fuel_fraction)
        f = self.fuel_fraction[order]
        if f.size == 1:
            return self.K[0], self.x_op[0], self.u_op[0]
        i = int(np.clip(np.searchsorted(f, fuel_fraction) - 1, 0, f.size - 2))
        w = float(np.clip((fuel_fraction - f[i]) / (f[i + 1] - f[i]), 0.0, 1.0))
        lo, hi = order[i], order[i + 1]

        def mix(a):
            return (1 - w) * a[lo] + w * a[hi]

        return mix(self.K), mix(self.x_op), mix(self.u_op)

    def closed_loop_eigenvalues(self, K: np.ndarray | None = None) -> np.ndarray:
        """Eigenvalues of ``Phi_i - Gamma_i K`` at every point, ``(n, n_aug)``, for the gain
        ``K`` (``(n_free, n_aug)``; default: each point's own gain K_i)."""
        gains = self.K if K is None else np.broadcast_to(K, self.K.shape)
        return np.array(
            [np.linalg.eigvals(P - G @ k) for P, G, k in zip(self.Phi, self.Gamma, gains)]
        )

    def spectral_radius(self, K: np.ndarray | None = None) -> np.ndarray:
        """Largest closed-loop eigenvalue modulus at every point (``< 1``: stable), ``(n,)``, for
        ``K`` as in :meth:`closed_loop_eigenvalues`."""
        return np.abs(self.closed_loop_eigenvalues(K)).max(axis=1)

    # ------------------------------------------------------------------ export / import
    def _meta(self) -> dict:
        return {
            "states": list(self.states),
            "state_units": [unit(s) for s in self.states],
            "outputs": list(self.outputs),
            "output_units": [unit(self.reference["outputs"][o][0]) for o in self.outputs],
            "controls": list(self.controls),
            "control_units": [unit(c) for c in self.controls],
            "ts": self.ts,
            "reference": self.reference,
            "weights": self.weights,
            "description": self.description,
            "law": CONTROL_LAW,
            "layout": "K[i] (n_free, n_states + n_outputs) at fuel_fraction[i]; x_op (n, "
            "n_states); u_op (n, n_free); A, B continuous; Phi, Gamma discrete with the "
            "integrals (n_states + n_outputs)",
        }

    def save(self, path: str | Path) -> Path:
        """Write the schedule to ``path``, a ``.npz``, ``.mat`` or ``.json`` file chosen by the
        suffix (atomically); each holds the arrays, the names, the units, the reference and the
        law. Returns the path."""
        meta = self._meta()
        mat_extra = {
            key: np.array(meta[key], dtype=object) for key in ("states", "outputs", "controls")
        }
        mat_extra["law"] = CONTROL_LAW
        arrays = {n: getattr(self, n) for n in _ARRAYS}
        return save_arrays(path, arrays, meta, SCHEDULE_FORMATS, "schedule", mat_extra)

    @classmethod
    def load(cls, path: str | Path) -> GainSchedule:
        """Read a schedule written by :meth:`save` from ``path`` (format by suffix)."""
        arrays, meta = load_arrays(path, _ARRAYS, SCHEDULE_FORMATS, "a gain schedule")
        return cls(
            **arrays,
            states=tuple(meta["states"]),
            outputs=tuple(meta["outputs"]),
            controls=tuple(meta["controls"]),
            ts=float(meta["ts"]),
            reference=meta["reference"],
            weights=meta["weights"],
            description=meta["description"],
        )
