"""The flight computer's sensors as CasADi expressions of the model's state, and their noise.

Six sensors, each a :class:`Sensor` built from a TOML section ``[sensors.<kind>]``
(:data:`SENSOR_FIELDS` lists every field with its default, unit and meaning):

* ``imu`` — specific force at the IMU (body axes, m/s²) and body rates (rad/s), each with a
  bias that walks (random walk) and white noise. The specific force is the inertial acceleration
  of the IMU's point less gravity: the model's :attr:`~airship_casadi.model.AirshipModel.f`
  gives ``U̇`` and ``ω̇``, the rest is kinematics (``V = U + R W``,
  ``a = V̇ + ω × V + ω̇ × r + ω × (ω × r)``, ``f = a − R g``).
* ``gnss`` — NED position of the CV (m) and NED ground velocity (m/s, the model's position rate),
  sampled with a latency.
* ``baro`` — barometric altitude (m, the model's ``altitude`` output).
* ``air_data`` — airspeed (m/s) and, with ``vanes = true``, angle of attack and sideslip (rad).
* ``magnetometer`` — heading ψ (rad, wrapped to (−π, π]).
* ``fuel_gauge`` — fuel mass of each tank (kg): biased (one unknown offset per tank and flight),
  slosh noise, quantised.

Every output is the noiseless value of a CasADi expression of ``(x, u, wind, p, bias)`` on the
one model (:meth:`Sensor.expression`), so the filters differentiate the same expressions the
measurements are generated from. The noise (:meth:`SensorSuite.measure`) is drawn from one
seeded ``numpy.random.Generator``: a seed gives the same measurements every time.

The defaults are datasheet-level numbers of sensors a small airship carries (``docs/estimation.md``
names the device classes). White noise of an averaged sensor is ``density · sqrt(rate)`` per
sample (the mean over one sample period).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..conventions import rotation_body_from_ned
from ..errors import InputError
from ..layout import fuel_state_name
from ..model import AirshipModel
from ..trajectory import Trajectory
from ..validation import is_number, read_toml

__all__ = [
    "SENSOR_FIELDS",
    "SENSOR_KINDS",
    "Sensor",
    "SensorSuite",
    "Measurements",
    "wrap_angle",
]

#: Every sensor's TOML fields: ``kind -> {field: (default, unit, rule, meaning)}``. Rules:
#: ``"rate"`` (> 0), ``"noise"`` (>= 0; must be given in a section read from a file),
#: ``"nonnegative"`` (>= 0), ``"vector"`` (three numbers), ``"bool"``.
SENSOR_FIELDS: dict[str, dict[str, tuple[Any, str, str, str]]] = {
    "imu": {
        "rate": (10.0, "Hz", "rate", "output rate (the 1 kHz samples averaged per period)"),
        "accel_noise_density": (6.9e-4, "m/s^2/sqrt(Hz)", "noise", "accelerometer white noise"),
        "gyro_noise_density": (4.9e-5, "rad/s/sqrt(Hz)", "noise", "gyro white noise"),
        "accel_bias_walk": (1e-4, "m/s^2/sqrt(s)", "noise", "accelerometer bias random walk"),
        "gyro_bias_walk": (1e-5, "rad/s/sqrt(s)", "noise", "gyro bias random walk"),
        "accel_bias_std": (0.05, "m/s^2", "noise", "accelerometer bias at take-off (1 sigma)"),
        "gyro_bias_std": (5e-3, "rad/s", "noise", "gyro bias at take-off (1 sigma)"),
        "position": ((0.0, 0.0, 0.0), "m", "vector", "IMU position, body axes from the CV"),
    },
    "gnss": {
        "rate": (5.0, "Hz", "rate", "fix rate"),
        "horizontal_std": (2.1, "m", "noise", "north and east position noise (1 sigma)"),
        "vertical_std": (4.0, "m", "noise", "down position noise (1 sigma)"),
        "velocity_std": (0.05, "m/s", "noise", "velocity noise per NED axis (1 sigma)"),
        "latency": (0.1, "s", "nonnegative", "age of a fix when it arrives"),
    },
    "baro": {
        "rate": (10.0, "Hz", "rate", "output rate"),
        "altitude_std": (0.5, "m", "noise", "altitude noise (1 sigma)"),
    },
    "air_data": {
        "rate": (10.0, "Hz", "rate", "output rate"),
        "airspeed_std": (0.3, "m/s", "noise", "airspeed noise (1 sigma)"),
        "vanes": (False, "", "bool", "also measure angle of attack and sideslip"),
        "vane_std": (8.7e-3, "rad", "noise", "vane noise (1 sigma)"),
    },
    "magnetometer": {
        "rate": (10.0, "Hz", "rate", "output rate"),
        "heading_std": (0.035, "rad", "noise", "heading noise (1 sigma)"),
    },
    "fuel_gauge": {
        "rate": (1.0, "Hz", "rate", "output rate"),
        "slosh_std": (0.03, "kg", "noise", "slosh noise (1 sigma)"),
        "bias_std": (0.04, "kg", "noise", "gauge offset of a flight (1 sigma)"),
        "quantum": (0.02, "kg", "noise", "reading resolution (0: not quantised)"),
    },
}
#: The sensor kinds, in the order a suite lists them.
SENSOR_KINDS: tuple[str, ...] = tuple(SENSOR_FIELDS)
#: Relative slack when comparing rates and periods with the time step.
_RATE_SLACK = 1e-9


def wrap_angle(a):
    """``a`` wrapped to (−π, π] (rad; NumPy arrays or floats)."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def _check_field(kind: str, name: str, value: Any, rule: str, unit: str) -> Any:
    where = f"sensors.{kind}.{name}"
    u = f" {unit}" if unit else ""
    if rule == "bool":
        if not isinstance(value, bool):
            raise InputError(f"{where} must be true or false, got {value!r}")
        return value
    if rule == "vector":
        vals = list(value) if isinstance(value, (list, tuple)) else None
        if vals is None or len(vals) != 3 or not all(is_number(v) for v in vals):
            raise InputError(f"{where} must be three numbers{u}, got {value!r}")
        if not all(math.isfinite(float(v)) for v in vals):
            raise InputError(f"{where} must be finite{u}, got {value!r}")
        return tuple(float(v) for v in vals)
    if not is_number(value) or not math.isfinite(float(value)):
        raise InputError(f"{where} must be a finite number{u}, got {value!r}")
    v = float(value)
    if rule == "rate" and v <= 0:
        raise InputError(f"{where} must be > 0{u}, got {v:g}")
    if rule in ("noise", "nonnegative") and v < 0:
        raise InputError(f"{where} must be >= 0{u}, got {v:g}")
    return v


@dataclass(frozen=True)
class Sensor:
    """One sensor: its channels, rate, noise, bias states and settings.

    Parameters
    ----------
    kind : str
        One of :data:`SENSOR_KINDS`.
    settings : mapping
        Its fields (:data:`SENSOR_FIELDS`), validated; missing ones take the defaults.
    n_tanks : int
        Fuel tanks of the airship (the gauge has one channel per tank).

    Examples
    --------
    >>> Sensor("gnss", {}).channels
    ('gnss_x', 'gnss_y', 'gnss_z', 'gnss_vn', 'gnss_ve', 'gnss_vd')
    >>> Sensor("baro", {"altitude_std": -1.0})
    Traceback (most recent call last):
    ...
    airship_casadi.errors.InputError: sensors.baro.altitude_std must be >= 0 m, got -1
    """

    kind: str
    settings: Mapping[str, Any] = field(default_factory=dict)
    n_tanks: int = 1

    def __post_init__(self) -> None:
        if self.kind not in SENSOR_FIELDS:
            raise InputError(f"sensor kind must be one of {list(SENSOR_KINDS)}, got {self.kind!r}")
        spec = SENSOR_FIELDS[self.kind]
        unknown = sorted(set(self.settings) - set(spec) - {"enabled"})
        if unknown:
            raise InputError(
                f"sensors.{self.kind}: unknown field(s) {unknown}; fields are {list(spec)}"
            )
        values = {
            name: _check_field(self.kind, name, self.settings.get(name, d), rule, unit)
            for name, (d, unit, rule, _) in spec.items()
        }
        object.__setattr__(self, "settings", values)

    def __getitem__(self, name: str) -> Any:
        return self.settings[name]

    @property
    def rate(self) -> float:
        """Output rate (Hz)."""
        return self.settings["rate"]

    @property
    def latency(self) -> float:
        """Age of a sample when it arrives (s; 0 but for the GNSS)."""
        return self.settings.get("latency", 0.0)

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the sensor's output channels."""
        k = self.kind
        if k == "imu":
            return tuple(f"imu_{q}{a}" for q in ("f", "w") for a in "xyz")
        if k == "gnss":
            return tuple(f"gnss_{c}" for c in ("x", "y", "z", "vn", "ve", "vd"))
        if k == "baro":
            return ("baro_altitude",)
        if k == "air_data":
            return ("airspeed", "vane_alpha", "vane_beta") if self["vanes"] else ("airspeed",)
        if k == "magnetometer":
            return ("heading",)
        return tuple(f"gauge_{j + 1}" for j in range(self.n_tanks))

    @property
    def angles(self) -> tuple[bool, ...]:
        """Per channel: whether it is an angle whose innovation wraps to (−π, π]."""
        return tuple(c == "heading" for c in self.channels)

    @property
    def noise_std(self) -> np.ndarray:
        """White-noise standard deviation of each channel per sample (channel units)."""
        s, k = self.settings, self.kind
        if k == "imu":
            root = math.sqrt(s["rate"])
            accel, gyro = s["accel_noise_density"] * root, s["gyro_noise_density"] * root
            return np.r_[[accel] * 3, [gyro] * 3]
        if k == "gnss":
            return np.r_[[s["horizontal_std"]] * 2, s["vertical_std"], [s["velocity_std"]] * 3]
        if k == "baro":
            return np.array([s["altitude_std"]])
        if k == "air_data":
            return np.r_[s["airspeed_std"], [s["vane_std"]] * (len(self.channels) - 1)]
        if k == "magnetometer":
            return np.array([s["heading_std"]])
        return np.full(self.n_tanks, s["slosh_std"])

    @property
    def variance(self) -> np.ndarray:
        """Measurement-noise variance the filters assume per channel: the white noise, and the
        quantisation's ``quantum² / 12`` for the gauge."""
        q = self.settings.get("quantum", 0.0)
        return self.noise_std**2 + q**2 / 12.0

    # ------------------------------------------------------------------ bias states
    @property
    def bias_names(self) -> tuple[str, ...]:
        """Names of the sensor's bias states (IMU: six walking biases; gauge: one offset per
        tank; others: none)."""
        if self.kind == "imu":
            return tuple(f"bias_{c}" for c in self.channels)
        if self.kind == "fuel_gauge":
            return tuple(f"bias_{c}" for c in self.channels)
        return ()

    @property
    def bias_std(self) -> np.ndarray:
        """Standard deviation of each bias at take-off (channel units)."""
        s = self.settings
        if self.kind == "imu":
            return np.r_[[s["accel_bias_std"]] * 3, [s["gyro_bias_std"]] * 3]
        if self.kind == "fuel_gauge":
            return np.full(self.n_tanks, s["bias_std"])
        return np.zeros(0)

    @property
    def bias_walk(self) -> np.ndarray:
        """Random-walk intensity of each bias (channel units per sqrt(s); 0: constant)."""
        s = self.settings
        if self.kind == "imu":
            return np.r_[[s["accel_bias_walk"]] * 3, [s["gyro_bias_walk"]] * 3]
        return np.zeros(len(self.bias_names))

    def add_noise(self, clean: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The readings of the noiseless outputs ``clean`` (``(samples, channels)``, biases
        included): plus white noise drawn from ``rng``, quantised (the gauge) and wrapped
        (angles)."""
        noisy = clean + self.noise_std * rng.standard_normal(clean.shape)
        quantum = self.settings.get("quantum", 0.0)
        if quantum > 0:
            noisy = quantum * np.round(noisy / quantum)
        for c, is_angle in enumerate(self.angles):
            if is_angle:
                noisy[:, c] = wrap_angle(noisy[:, c])
        return noisy

    # ------------------------------------------------------------------ the expression
    def expression(self, model: AirshipModel, x, u, wind, bias, p=None):
        """The noiseless output (bias included) as a CasADi expression.

        Parameters
        ----------
        model : AirshipModel
            The airship; its :attr:`~airship_casadi.model.AirshipModel.f` and
            :attr:`~airship_casadi.model.AirshipModel.outputs` give every physical quantity.
        x, u, wind : casadi.SX
            State, controls and wind input of the model (its layouts).
        bias : casadi.SX
            The sensor's bias states (:attr:`bias_names`; empty for most sensors).
        p : casadi.SX, optional
            The model's symbolic parameters, if it has any.

        Returns
        -------
        casadi.SX
            One entry per channel (:attr:`channels`).
        """
        args = (x, u, wind) + ((p,) if model.parameter_names else ())
        lay = model.layout
        k = self.kind
        if k == "imu":
            st = lay.state.split(x)
            xdot = model.f(*args)
            U, omega = x[lay.state.slice("velocity")], x[lay.state.slice("rates")]
            R = rotation_body_from_ned(st["phi"], st["theta"], st["psi"])
            W, dW = wind[lay.wind.slice("velocity")], wind[lay.wind.slice("rate")]
            RW = R @ W
            V = U + RW
            Vdot = xdot[lay.state.slice("velocity")] + R @ dW - ca.cross(omega, RW)
            omega_dot = xdot[lay.state.slice("rates")]
            r = ca.DM(self["position"])
            acc = Vdot + ca.cross(omega, V) + ca.cross(omega_dot, r)
            acc = acc + ca.cross(omega, ca.cross(omega, r))
            specific = acc - R @ ca.DM([0.0, 0.0, model.params.gravity])
            return ca.vertcat(specific, omega) + bias
        if k == "gnss":
            xdot = model.f(*args)
            return ca.vertcat(x[lay.state.slice("position")], xdot[lay.state.slice("position")])
        outputs = dict(zip(model.output_names, model.outputs(*args)))
        if k == "baro":
            return outputs["altitude"]
        if k == "air_data":
            names = ("airspeed", "alpha", "beta") if self["vanes"] else ("airspeed",)
            return ca.vertcat(*(outputs[n] for n in names))
        if k == "magnetometer":
            return x[lay.state.index("psi")]
        fuel = [x[lay.state.index(fuel_state_name(j))] for j in range(self.n_tanks)]
        return ca.vertcat(*fuel) + bias


@dataclass(frozen=True)
class Measurements:
    """Sensor samples on the filter's time grid (``NaN`` where a sensor gave no sample).

    Parameters
    ----------
    t : numpy.ndarray
        The grid (s): one entry per filter step, the fastest sensor's period apart.
    values : dict of str to numpy.ndarray
        Sensor kind -> ``(len(t), channels)`` samples (channel units; ``NaN``: none at that time).
    controls : numpy.ndarray
        ``(len(t), nu)``: the logged controls, held over each step (N, rad, kg/s).
    biases : dict of str to numpy.ndarray
        Sensor kind -> ``(len(t), bias states)`` true biases (for consistency checks; may be
        empty for a recorded flight).
    truth : Trajectory or None
        The true flight the samples were drawn from (``None`` for a recorded log).
    seed : int or None
        The noise seed.
    """

    t: np.ndarray
    values: dict[str, np.ndarray]
    controls: np.ndarray
    biases: dict[str, np.ndarray] = field(default_factory=dict)
    truth: Trajectory | None = None
    seed: int | None = None

    @property
    def dt(self) -> float:
        """The filter's step (s)."""
        return float(self.t[1] - self.t[0])

    def to_trajectory(self, suite: SensorSuite, control_names) -> Trajectory:
        """The samples as a recorded flight log: channels of every sensor of ``suite``
        (:attr:`Sensor.channels`, ``NaN`` where none) and the controls ``control_names``
        (the model's ``control_names``), on :attr:`t` (what :meth:`SensorSuite.from_log`
        reads back)."""
        channels = {}
        for s in suite.sensors:
            for c, name in enumerate(s.channels):
                channels[name] = self.values[s.kind][:, c]
        for c, name in enumerate(control_names):
            channels[name] = self.controls[:, c]
        return Trajectory(self.t, channels, meta={"log": "sensor samples and controls"})


class SensorSuite:
    """The sensors a flight computer reads: :class:`Sensor` objects by kind.

    Parameters
    ----------
    sensors : sequence of Sensor
        At most one of each kind; the IMU is required (it sets the filters' rate, the fastest).

    Examples
    --------
    >>> suite = SensorSuite.default()
    >>> suite.kinds
    ('imu', 'gnss', 'baro', 'air_data', 'magnetometer', 'fuel_gauge')
    >>> suite.without("fuel_gauge").kinds[-1]
    'magnetometer'
    """

    def __init__(self, sensors: Sequence[Sensor]):
        kinds = [s.kind for s in sensors]
        if len(set(kinds)) != len(kinds):
            raise InputError(f"sensors: each kind at most once, got {kinds}")
        order = {k: i for i, k in enumerate(SENSOR_KINDS)}
        self.sensors: tuple[Sensor, ...] = tuple(sorted(sensors, key=lambda s: order[s.kind]))
        self._functions: dict[tuple, ca.Function] = {}
        if "imu" not in kinds:
            raise InputError("sensors: an imu section is required (it sets the filter's rate)")
        fastest = max(s.rate for s in self.sensors)
        if fastest > self["imu"].rate * (1 + _RATE_SLACK):
            raise InputError(
                f"sensors.imu.rate = {self['imu'].rate:g} Hz must be the fastest rate "
                f"(another sensor runs at {fastest:g} Hz)"
            )

    @classmethod
    def default(cls, n_tanks: int = 1, vanes: bool = False) -> SensorSuite:
        """Every sensor with its default settings (``n_tanks`` gauge channels; ``vanes``: the
        air data also measures alpha and beta)."""
        return cls(
            [Sensor(k, {"vanes": vanes} if k == "air_data" else {}, n_tanks) for k in SENSOR_KINDS]
        )

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any], n_tanks: int = 1) -> SensorSuite:
        """A suite from ``table``, a TOML file's top level (its ``sensors`` table: one section
        per sensor fitted, ``n_tanks`` gauge channels);
        in each, every noise field (rule ``"noise"`` in :data:`SENSOR_FIELDS`) must be given,
        the others default; ``enabled = false`` leaves a section's sensor out."""
        sensors = table.get("sensors") if isinstance(table, Mapping) else None
        if not isinstance(sensors, Mapping):
            raise InputError("sensor file: no [sensors] table (sections [sensors.imu], ...)")
        unknown = sorted(set(sensors) - set(SENSOR_KINDS))
        if unknown:
            raise InputError(
                f"sensors: unknown sensor(s) {unknown}; kinds are {list(SENSOR_KINDS)}"
            )
        out = []
        for kind, section in sensors.items():
            if not isinstance(section, Mapping):
                raise InputError(f"sensors.{kind} must be a table, got {section!r}")
            enabled = section.get("enabled", True)
            if not isinstance(enabled, bool):
                raise InputError(f"sensors.{kind}.enabled must be true or false, got {enabled!r}")
            for name, (_, unit, rule, what) in SENSOR_FIELDS[kind].items():
                if rule == "noise" and name not in section:
                    raise InputError(f"sensors.{kind}.{name} is missing ({what}, {unit})")
            if enabled:
                out.append(Sensor(kind, dict(section), n_tanks))
        return cls(out)

    @classmethod
    def from_toml(cls, path: str | Path, n_tanks: int = 1) -> SensorSuite:
        """A suite from the TOML file ``path`` with ``n_tanks`` gauge channels
        (:meth:`from_mapping`)."""
        return cls.from_mapping(read_toml(path, "sensor file"), n_tanks)

    def to_toml(self) -> str:
        """The suite as the TOML text :meth:`from_toml` reads back."""
        lines = []
        for s in self.sensors:
            lines.append(f"[sensors.{s.kind}]")
            for name, value in s.settings.items():
                if isinstance(value, bool):
                    text = "true" if value else "false"
                elif isinstance(value, tuple):
                    text = "[" + ", ".join(repr(v) for v in value) + "]"
                else:
                    text = repr(value)
                lines.append(f"{name} = {text}")
            lines.append("")
        return "\n".join(lines)

    @property
    def kinds(self) -> tuple[str, ...]:
        """The sensors' kinds, in the suite's order."""
        return tuple(s.kind for s in self.sensors)

    def __getitem__(self, kind: str) -> Sensor:
        for s in self.sensors:
            if s.kind == kind:
                return s
        raise InputError(f"no {kind!r} sensor in the suite (it has {list(self.kinds)})")

    def __contains__(self, kind: object) -> bool:
        return kind in self.kinds

    def without(self, *kinds: str) -> SensorSuite:
        """The suite with the sensors ``kinds`` left out (a failed gauge: ``"fuel_gauge"``)."""
        return SensorSuite([s for s in self.sensors if s.kind not in kinds])

    @property
    def dt(self) -> float:
        """The filter's step: the IMU's period (s)."""
        return 1.0 / self["imu"].rate

    def every(self, sensor: Sensor) -> int:
        """Filter steps between two samples of ``sensor``; :class:`InputError` if its period is
        not a whole number of steps."""
        n = self["imu"].rate / sensor.rate
        if abs(n - round(n)) > 1e-6 * n:
            raise InputError(
                f"sensors.{sensor.kind}.rate = {sensor.rate:g} Hz: its period must be a whole "
                f"number of imu periods ({self.dt:g} s)"
            )
        return round(n)

    def check_step(self, step: float) -> None:
        """:class:`InputError` if a sensor is faster than the integrator's output step ``step``
        (s) allows, or its period is not a whole number of steps."""
        for s in self.sensors:
            if s.rate * step > 1 + _RATE_SLACK:
                raise InputError(
                    f"sensors.{s.kind}.rate = {s.rate:g} Hz is above the integrator's "
                    f"{1 / step:g} Hz (step {step:g} s)"
                )
        ratio = self.dt / step
        if abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise InputError(
                f"sensors.imu.rate = {self['imu'].rate:g} Hz: its period must be a whole number "
                f"of integrator steps ({step:g} s)"
            )

    # ------------------------------------------------------------------ functions
    def function(self, model: AirshipModel, sensor: Sensor, latency: bool = False) -> ca.Function:
        """``h(x, u, wind, bias[, p]) -> y``: the noiseless output of ``sensor`` on ``model``
        as a Function (built once per model and sensor).

        With ``latency=True`` the output is that of ``latency`` seconds ago, to first order:
        ``h − L (∂h/∂x) f`` (the model's state rate; controls and wind held)."""
        key = (model, sensor.kind, latency)
        if key not in self._functions:
            self._functions[key] = self._function(model, sensor, latency)
        return self._functions[key]

    @staticmethod
    def _function(model: AirshipModel, sensor: Sensor, latency: bool) -> ca.Function:
        x = ca.SX.sym("x", model.nx)
        u = ca.SX.sym("u", model.nu)
        wind = ca.SX.sym("wind", model.nw)
        b = ca.SX.sym("b", len(sensor.bias_names))
        extra = [ca.SX.sym("p", len(model.parameter_names))] if model.parameter_names else []
        y = sensor.expression(model, x, u, wind, b, *extra)
        if latency and sensor.latency > 0:
            y = y - sensor.latency * ca.jtimes(y, x, model.f(x, u, wind, *extra))
        return ca.Function(f"sensor_{sensor.kind}", [x, u, wind, b, *extra], [y])

    def from_log(self, model: AirshipModel, log: Trajectory) -> Measurements:
        """The measurements of a recorded flight ``log`` of ``model``: a channel per sensor
        channel of the suite (``NaN`` where that sensor gave no sample) and per control.

        The times must be finite, strictly increasing and one IMU period apart (no gaps); a
        sensor channel may be ``NaN`` between its samples but nowhere else infinite; every
        control must be finite. Each fault is a one-line :class:`InputError` naming the channel
        or the time."""
        t = np.asarray(log.t, dtype=float)
        if t.size < 2 or not np.all(np.isfinite(t)):
            raise InputError("log: the time column t must hold at least two finite times")
        step = np.diff(t)
        if np.any(step <= 0):
            k = int(np.argmax(step <= 0)) + 1
            raise InputError(f"log: time is not increasing at row {k} (t = {t[k]:g} s)")
        gap = np.abs(step - self.dt) > 1e-6 * self.dt
        if np.any(gap):
            k = int(np.argmax(gap))
            raise InputError(
                f"log: step {step[k]:g} s after t = {t[k]:g} s; the samples must be one IMU "
                f"period ({self.dt:g} s) apart, without gaps"
            )
        values = {}
        for s in self.sensors:
            cols = []
            for name in s.channels:
                if name not in log:
                    raise InputError(f"log: no channel {name!r} (sensors.{s.kind})")
                col = log[name]
                if np.any(np.isinf(col)):
                    raise InputError(f"log: channel {name!r} holds an infinite value")
                cols.append(col)
            block = np.column_stack(cols)
            ragged = np.isnan(block).any(axis=1) & ~np.isnan(block).all(axis=1)
            if ragged.any():
                k = int(np.argmax(ragged))
                raise InputError(
                    f"log: sensors.{s.kind} has NaN in some channels only at t = {t[k]:g} s"
                )
            values[s.kind] = block
        controls = []
        for name in model.control_names:
            if name not in log:
                raise InputError(f"log: no control channel {name!r}")
            if not np.all(np.isfinite(log[name])):
                raise InputError(f"log: control channel {name!r} holds NaN or inf")
            controls.append(log[name])
        return Measurements(t, values, np.column_stack(controls))

    # ------------------------------------------------------------------ noise
    def measure(self, model: AirshipModel, truth: Trajectory, seed: int = 0) -> Measurements:
        """Sample every sensor along the true flight ``truth`` with seeded noise.

        Parameters
        ----------
        model : AirshipModel
            The model that flew ``truth``.
        truth : Trajectory
            A dense run (states, controls and wind channels, e.g. from
            :func:`~airship_casadi.simulation.simulate`) on an even grid whose step divides the
            IMU's period.
        seed : int
            Seed of the noise, the biases and their walks.

        Returns
        -------
        Measurements
            On the IMU's grid; a GNSS sample at ``t`` is the flight at ``t − latency``
            (linear interpolation of the dense states); none before the flight's start.
        """
        t_all = np.asarray(truth.t, dtype=float)
        steps = np.diff(t_all)
        if t_all.size < 2 or np.ptp(steps) > 1e-9 * steps.max():
            raise InputError("truth: the flight must be sampled on an even grid of >= 2 times")
        self.check_step(float(steps[0]))
        stride = round(self.dt / steps[0])
        t = t_all[::stride]
        rng = np.random.default_rng(seed)
        lay = model.layout
        states = truth.matrix(lay.state.names)
        controls = truth.matrix(lay.control.names)
        calm = not all(n in truth for n in lay.wind.names)
        winds = np.zeros((t_all.size, model.nw)) if calm else truth.matrix(lay.wind.names)
        if model.parameter_names:
            raise InputError("model: measure with the numeric model (no symbolic parameters)")
        values, biases = {}, {}
        for s in self.sensors:
            n_b = len(s.bias_names)
            bias = np.zeros((t.size, n_b))
            if n_b:
                walk = s.bias_walk * math.sqrt(self.dt) * rng.standard_normal((t.size, n_b))
                walk[0] = s.bias_std * rng.standard_normal(n_b)
                bias = np.cumsum(walk, axis=0)
            every = self.every(s)
            idx = np.arange(0, t.size, every)
            t_s = t[idx] - s.latency
            keep = t_s >= t_all[0] - 1e-12
            idx, t_s = idx[keep], t_s[keep]
            held = np.searchsorted(t_all, t_s + 1e-9 * steps[0], side="right") - 1
            ctl = controls[np.minimum(held, t_all.size - 2)]
            h = self.function(model, s).map(t_s.size)
            args = [_at(t_s, t_all, states).T, ctl.T, _at(t_s, t_all, winds).T, bias[idx].T]
            clean = np.asarray(h(*args)).T.reshape(t_s.size, -1)
            out = np.full((t.size, len(s.channels)), np.nan)
            out[idx] = s.add_noise(clean, rng)
            values[s.kind] = out
            biases[s.kind] = bias
        return Measurements(t, values, controls[::stride], biases, truth, seed)


def _at(t_s: np.ndarray, t_all: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``rows`` (one per time of ``t_all``) linearly interpolated at the times ``t_s``."""
    return np.column_stack([np.interp(t_s, t_all, col) for col in rows.T])
