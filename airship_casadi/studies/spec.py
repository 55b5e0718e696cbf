"""A study's spec: the job, the base airship, the axes — read from TOML or given as a dict.

::

    job = "modes"                      # a job of airship_casadi.studies.jobs.JOBS
    title = "Pitch damping over tank position and fuel"
    params = "AS500"                   # or a parameter TOML file, relative to the spec
    codegen = false                    # false, true or "auto"

    [modes]                            # the job's settings (here: the trim request)
    controls = { T_main = 20.0 }

    [grid]                             # the Cartesian product of these axes (last varies fastest)
    "tank.x" = { start = -0.95, stop = 0.95, num = 20 }
    fuel_fraction = [0.0, 0.25, 0.5, 0.75, 1.0]

    [sample]                           # n seeded random draws (crossed with the grid, if any)
    n = 200
    seed = 1
    [sample.axes]
    "turbulence.seed" = { integers = [0, 1_000_000] }

    [plot]                             # optional; default for a two-axis grid: the job's output
    x = "tank.x"
    y = "fuel_fraction"
    value = "pitch_pendulum.damping"

An axis names a field: a job field (``fuel_fraction``, ``airspeed``, ``turbulence.seed`` …; see
the job) or a parameter path (``tank.x``, ``rigid_cm.z``, ``aero.CM1``:
:mod:`~airship_casadi.studies.fields`). Dotted names may be quoted (``"tank.x" = …``) or written
as TOML dotted keys (``tank.x = …``). A grid axis is a list of values or ``{start, stop, num}``
(``num`` evenly spaced values, ends included). A sample axis is one distribution:
``{uniform = [lo, hi]}``, ``{normal = [mean, std]}``, ``{integers = [lo, hi]}`` (``lo <= k < hi``)
or ``{choice = [v1, v2, …]}``.

**Cases** are the grid's product crossed with the ``n`` draws (every grid point sees the same
draws: common random numbers), numbered from 0 in that order. The draws come from
``numpy.random.default_rng(seed)``, one axis after the other in the spec's order, ``n`` at a
time: the same spec gives the same cases on any machine and executor. Every case's inputs are
columns of the result table, so a study's cases stay on record even where a NumPy release
changed its random streams; :attr:`StudySpec.fingerprint` covers them, so resuming a study whose
cases would differ is refused.

Every problem — an unknown key or field, an empty axis, a value of the wrong type or outside its
range — is an :class:`~airship_casadi.errors.InputError` of one line naming the key
(``grid.fuel_fraction[2] must be a number, got 'half'``).
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ParameterError
from ..params import EXAMPLES, AirshipParams
from ..settings import CodegenOptions
from .fields import Field, parameter_field, parameter_slot, with_parameters
from .job import Job
from .jobs import get_job

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["StudySpec", "Axis", "load_spec", "DISTRIBUTIONS", "RESERVED_COLUMNS", "MAX_CASES"]

#: The distributions of a sample axis and their arguments.
DISTRIBUTIONS = {
    "uniform": "[lo, hi]",
    "normal": "[mean, std]",
    "integers": "[lo, hi] (lo <= k < hi)",
    "choice": "[v1, v2, ...]",
}
#: Column names of the result table that are not fields.
RESERVED_COLUMNS = ("case", "status", "error")
_LINSPACE = ("start", "stop", "num")
_TOP = ("job", "title", "params", "codegen", "max_cases", "grid", "sample", "plot")
#: Default largest number of cases of a study (the spec's ``max_cases`` raises it).
MAX_CASES = 1_000_000


@dataclass(frozen=True)
class Axis:
    """One axis of a study: a field and its values (grid) or distribution (sample).

    Parameters
    ----------
    field : Field
        What the axis sets.
    values : tuple
        The grid values (empty for a sample axis).
    distribution : tuple
        ``(name, arguments)`` of a sample axis (empty for a grid axis).
    """

    field: Field
    values: tuple = ()
    distribution: tuple = ()

    @property
    def name(self) -> str:
        """The field's name (the axis's column in the table)."""
        return self.field.name


def _flatten(table: Any, where: str, is_leaf) -> dict[str, Any]:
    """The axes of ``table`` by dotted name: nested tables are namespaces (TOML dotted keys)
    until ``is_leaf`` says a value is an axis definition."""
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table of axes, got {table!r}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        inner = (
            {f"{key}.{sub}": v for sub, v in _flatten(value, f"{where}.{key}", is_leaf).items()}
            if isinstance(value, Mapping) and value and not is_leaf(value)
            else {key: value}
        )
        for name, v in inner.items():
            if name in out:  # "tank.x" = … and tank.x = … (a dotted key): one axis given twice
                raise InputError(f"{where}.{name}: given twice; an axis appears once")
            out[name] = v
    return out


class StudySpec:
    """A checked study spec (module docstring): use :meth:`from_dict` or :func:`load_spec`.

    Parameters
    ----------
    data : mapping
        The spec as plain data (the TOML's content).
    base_dir : str or Path, optional
        Folder of a relative ``params`` file name (default the working directory).

    Attributes
    ----------
    job : Job
        The job.
    title : str
        Free-form title.
    params : dict
        The base parameter set, plain data (:meth:`AirshipParams.to_dict` form).
    settings : dict
        The job's checked settings.
    codegen : bool or str
        The code-generation switch of every case.
    grid, sample : tuple of Axis
        The grid axes and the sample axes.
    n_samples : int
        Draws of the sample axes (1 when there are none).
    seed : int or None
        Seed of the draws.
    parameter_paths : set of str
        The axes that are parameter paths (the others are job fields).
    plot : dict or None
        ``{"x", "y", "value"}`` of the two-axis plot, or None for none.
    """

    def __init__(self, data: Mapping, base_dir: str | Path | None = None):
        if not isinstance(data, Mapping):
            raise InputError(f"a study spec must be a table (dict), got {type(data).__name__}")
        if "job" not in data:
            raise InputError('job: missing; name one of the jobs, e.g. job = "modes"')
        self.job: Job = get_job(data["job"])
        for key in data:
            if key not in _TOP and key != self.job.name:
                raise InputError(
                    f"{key}: unknown key; a spec has {list(_TOP)} and the job's table "
                    f"[{self.job.name}]"
                )
        self.title = data.get("title", "")
        if not isinstance(self.title, str):
            raise InputError(f"title must be a string, got {self.title!r}")
        base = AirshipParams.as500()
        source = data.get("params", "AS500")
        if isinstance(source, Mapping):
            base = _params(lambda: AirshipParams.from_dict(dict(source)), "params")
        elif isinstance(source, str) and source.upper() != "AS500":
            path = Path(base_dir or ".") / source
            if source.lower() in EXAMPLES and not path.exists():  # as the command line's --params
                base = AirshipParams.example(source.lower())
            else:
                base = _params(lambda: AirshipParams.load_toml(path), "params")
        elif not isinstance(source, str):
            raise InputError(
                f'params must be "AS500", an example name {list(EXAMPLES)}, a file name or a '
                f"table, got {source!r}"
            )
        self.params: dict = json.loads(json.dumps(base.to_dict()))
        try:
            self.codegen = CodegenOptions.of(data.get("codegen", False)).enabled
        except InputError as exc:
            raise InputError(f"codegen: {exc}") from None
        self.settings = self.job.settings(data.get(self.job.name), self.job.name, base)
        self.max_cases = Field("max_cases", int).coerce(
            data.get("max_cases", MAX_CASES), "max_cases"
        )
        if self.max_cases < 1:
            raise InputError(f"max_cases must be >= 1, got {self.max_cases}")
        self.parameter_paths: set[str] = set()
        grid = _flatten(data.get("grid", {}), "grid", lambda v: set(v) <= set(_LINSPACE))
        self.grid = ()
        for name, v in grid.items():
            self.grid += (self._grid_axis(name, v),)
            self._check_size(0)
        self.sample, self.n_samples, self.seed = self._sample(data.get("sample"))
        names = [a.name for a in self.grid + self.sample]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise InputError(f"sample.axes.{twice[0]}: also a grid axis; an axis appears once")
        self._check_aliases()
        self._check_settings(data.get(self.job.name))
        self.plot = self._plot(data.get("plot"))
        self._cases: list[dict] | None = None

    @classmethod
    def from_dict(cls, data: Mapping, base_dir: str | Path | None = None) -> StudySpec:
        """The spec of ``data`` (the TOML's content as a dict); ``base_dir``: where a
        ``params`` file name is looked up (default the working directory).

        Parameters
        ----------
        data : mapping
            The spec (module docstring).
        base_dir : str or Path, optional
            Folder of relative file names.

        Returns
        -------
        StudySpec

        Examples
        --------
        >>> spec = StudySpec.from_dict(
        ...     {
        ...         "job": "modes",
        ...         "modes": {"controls": {"T_main": 20.0}},
        ...         "grid": {"tank.x": [0.95, -0.95], "fuel_fraction": [1.0, 0.5]},
        ...     }
        ... )
        >>> spec.cases()[:2]
        [{'tank.x': 0.95, 'fuel_fraction': 1.0}, {'tank.x': 0.95, 'fuel_fraction': 0.5}]
        """
        return cls(data, base_dir)

    @classmethod
    def of(cls, spec: StudySpec | Mapping | str | Path) -> StudySpec:
        """``spec`` as a :class:`StudySpec`: one already, a dict (:meth:`from_dict`) or the path
        of a TOML file (:func:`load_spec`)."""
        if isinstance(spec, StudySpec):
            return spec
        if isinstance(spec, (str, Path)):
            return load_spec(spec)
        return cls.from_dict(spec)

    # ------------------------------------------------------------------ fields and axes
    def field(self, name: str, where: str) -> Field:
        """The field an axis called ``name`` sets (a job field, else a parameter path); an error
        naming ``where`` if it is neither."""
        if not isinstance(name, str) or not name or name in RESERVED_COLUMNS:
            raise InputError(f"{where}: {name!r} is not a field name")
        job_field = self.job.field(name, self.settings)
        if job_field is not None:
            return job_field
        try:
            field = parameter_field(name, self.params)
        except InputError as exc:
            own = sorted(self.job.fields)
            raise InputError(
                f"{where}: unknown field (the {self.job.name} job's fields are {own}; "
                f"a parameter path such as tank.x, rigid_cm.z, aero.CM1: {exc})"
            ) from None
        self.parameter_paths.add(name)
        return field

    def _where(self, axis: Axis) -> str:
        return f"{'grid' if axis in self.grid else 'sample.axes'}.{axis.name}"

    def _check_size(self, n_samples: int, num: int = 1, where: str = "") -> None:
        """Refuse, before anything is allocated, a study of more than ``max_cases`` cases: the
        grid so far, times ``num`` values of a new axis, times ``n_samples`` draws."""
        n = math.prod(len(a.values) for a in self.grid) * num * max(n_samples, 1)
        if n > self.max_cases:
            raise InputError(
                f"{where or 'grid'}: the study would have {n:,} cases, more than max_cases = "
                f"{self.max_cases:,}; shrink the axes, or raise the limit with max_cases = N "
                "at the top of the spec (each case costs memory and a row)"
            )

    def _check_aliases(self) -> None:
        """Two parameter axes that set one number (``tank.x`` and ``tanks.main.full_cm.x``)
        would leave one of them without effect: refused."""
        seen: dict[tuple, str] = {}
        for axis in self.axes:
            if axis.name not in self.parameter_paths:
                continue
            slot = parameter_slot(axis.name, self.params)
            if slot in seen:
                raise InputError(
                    f"{self._where(axis)}: sets the same parameter as the axis {seen[slot]!r} "
                    f"({'.'.join(slot)}); keep one of them"
                )
            seen[slot] = axis.name

    def _check_settings(self, table: Any) -> None:
        """A setting of the job's table that an axis overrides, or that no case uses, is
        refused (it would be silently ignored)."""
        defaults = self.job.default_settings(table)
        given = [  # a default written out (as to_dict does) is not a choice
            k
            for k in (table if isinstance(table, Mapping) else {})
            if k not in defaults or table[k] != defaults[k]
        ]
        for axis in self.axes:
            if axis.name in given:
                raise InputError(
                    f"{self.job.name}.{axis.name}: also the axis {self._where(axis)}, which "
                    "sets it in every case; give it once"
                )
        axes = {a.name: a.values for a in self.axes}
        for key, why in self.job.unused_settings(self.settings, given, axes).items():
            raise InputError(f"{self.job.name}.{key}: no case uses it ({why}); remove it")

    def _check(self, field: Field, value: Any, where: str) -> Any:
        value = field.coerce(value, where)
        try:
            if field.name in self.parameter_paths:
                with_parameters(self.params, {field.name: value})
            else:
                self.job.check_values(self.settings, {field.name: value})
        except (InputError, ParameterError) as exc:
            raise InputError(f"{where} = {value!r}: {exc}") from None
        return value

    def _grid_axis(self, name: str, spec: Any) -> Axis:
        where = f"grid.{name}"
        field = self.field(name, where)
        if isinstance(spec, Mapping):
            missing = [k for k in _LINSPACE if k not in spec]
            if missing:
                raise InputError(f"{where}.{missing[0]}: missing; a range is {{start, stop, num}}")
            lo = Field("start").coerce(spec["start"], f"{where}.start")
            hi = Field("stop").coerce(spec["stop"], f"{where}.stop")
            num = Field("num", int).coerce(spec["num"], f"{where}.num")
            if num < 1:
                raise InputError(f"{where}: empty axis (num = {num}); give num >= 1")
            self._check_size(0, num, where)
            spec = np.linspace(lo, hi, num).tolist()
        elif isinstance(spec, (str, bytes)) or not isinstance(spec, (list, tuple)):
            raise InputError(
                f"{where} must be a list of values or {{start, stop, num}}, got {spec!r}"
            )
        if not spec:
            raise InputError(f"{where}: empty axis; give at least one value")
        self._check_size(0, len(spec), where)
        values = tuple(self._check(field, v, f"{where}[{i}]") for i, v in enumerate(spec))
        first: dict[Any, int] = {}
        for i, v in enumerate(values):
            if v in first:  # a repeated value would run (and count) the same cases twice
                raise InputError(
                    f"{where}[{i}] = {v!r} repeats {where}[{first[v]}]; give each value once"
                )
            first[v] = i
        return Axis(field, values)

    def _sample(self, table: Any) -> tuple[tuple[Axis, ...], int, int | None]:
        if table is None:
            return (), 1, None
        if not isinstance(table, Mapping):
            raise InputError(f"sample must be a table, got {table!r}")
        for key in table:
            if key not in ("n", "seed", "axes"):
                raise InputError(f"sample.{key}: unknown key; keys are ['axes', 'n', 'seed']")
        for key in ("n", "seed", "axes"):
            if key not in table:
                raise InputError(f"sample.{key}: missing")
        n = Field("n", int).coerce(table["n"], "sample.n")
        seed = Field("seed", int).coerce(table["seed"], "sample.seed")
        if n < 1:
            raise InputError(f"sample.n must be >= 1, got {n}")
        if seed < 0:
            raise InputError(f"sample.seed must be >= 0, got {seed}")
        self._check_size(n, 1, "sample.n")
        axes = _flatten(  # a table of tables is a namespace, anything else an axis
            table["axes"],
            "sample.axes",
            lambda v: not all(isinstance(x, Mapping) for x in v.values()),
        )
        if not axes:
            raise InputError("sample.axes: no axis; give at least one")
        rng = np.random.default_rng(seed)
        out = []
        for name, dist in axes.items():
            where = f"sample.axes.{name}"
            field = self.field(name, where)
            if not (
                isinstance(dist, Mapping) and len(dist) == 1 and next(iter(dist)) in DISTRIBUTIONS
            ):
                raise InputError(
                    f"{where} must be one distribution of {list(DISTRIBUTIONS)}, e.g. "
                    f"{{uniform = [0.0, 1.0]}}, got {dist!r}"
                )
            kind, args = next(iter(dist.items()))
            draws = self._draw(rng, kind, args, n, field, f"{where}.{kind}")
            values = tuple(self._check(field, v, f"{where} draw {i}") for i, v in enumerate(draws))
            out.append(Axis(field, values, (kind, list(args))))
        return tuple(out), n, seed

    @staticmethod
    def _draw(rng, kind: str, args: Any, n: int, field: Field, where: str) -> list:
        if isinstance(args, (str, bytes)) or not isinstance(args, (list, tuple)) or not args:
            raise InputError(f"{where} must be a list {DISTRIBUTIONS[kind]}, got {args!r}")
        if kind == "choice":
            picks = rng.integers(0, len(args), n)
            return [args[int(i)] for i in picks]
        if len(args) != 2:
            raise InputError(f"{where} must be {DISTRIBUTIONS[kind]}, got {args!r}")
        a, b = (Field(where).coerce(v, f"{where}[{i}]") for i, v in enumerate(args))
        if kind == "uniform":
            if not a < b:
                raise InputError(f"{where} must have lo < hi, got {args!r}")
            return rng.uniform(a, b, n).tolist()
        if kind == "normal":
            if b < 0:
                raise InputError(f"{where} must have std >= 0, got {args!r}")
            return rng.normal(a, b, n).tolist()
        if field.kind is not int or int(a) != a or int(b) != b or not a < b:
            raise InputError(
                f"{where}: integers need an integer field and integer bounds lo < hi, got {args!r}"
            )
        return [int(k) for k in rng.integers(int(a), int(b), n)]

    def _plot(self, table: Any) -> dict | None:
        names = [a.name for a in self.axes]
        if table is None:
            if len(self.grid) != 2 or self.sample or not self.job.default_plot:
                return None
            return {"x": names[0], "y": names[1], "value": self.job.default_plot}
        if not isinstance(table, Mapping):
            raise InputError(f"plot must be a table {{x, y, value}}, got {table!r}")
        for key in table:
            if key not in ("x", "y", "value"):
                raise InputError(f"plot.{key}: unknown key; keys are ['value', 'x', 'y']")
        out = {"x": table.get("x"), "y": table.get("y"), "value": table.get("value")}
        for key in ("x", "y"):
            if out[key] not in names:
                raise InputError(f"plot.{key} must be one of the axes {names}, got {out[key]!r}")
        if out["x"] == out["y"]:
            raise InputError("plot.y must differ from plot.x")
        out["value"] = out["value"] or self.job.default_plot
        if not isinstance(out["value"], str) or not self.job.has_output(
            out["value"], self.settings
        ):
            raise InputError(
                f"plot.value must be an output column of the {self.job.name} job (e.g. "
                f"{self.job.default_plot!r}; docs/studies.md lists them), got {out['value']!r}"
            )
        return out

    # ------------------------------------------------------------------ cases
    @property
    def axes(self) -> tuple[Axis, ...]:
        """Every axis: the grid's, then the sample's."""
        return self.grid + self.sample

    @property
    def n_cases(self) -> int:
        """Number of cases: the grid's size times the draws."""
        return math.prod(len(a.values) for a in self.grid) * self.n_samples

    def cases(self) -> list[dict]:
        """Every case's values (axis name -> value), in case order (module docstring)."""
        if self._cases is None:
            points = itertools.product(*(a.values for a in self.grid))
            draws = [{a.name: a.values[j] for a in self.sample} for j in range(self.n_samples)]
            self._cases = [
                {**dict(zip((a.name for a in self.grid), p)), **d} for p in points for d in draws
            ]
        return [dict(c) for c in self._cases]

    def to_dict(self) -> dict:
        """The spec as plain data, defaults filled in and axes expanded (written to
        ``study.json``); :meth:`from_dict` reads it back to the same cases."""
        grid = {a.name: list(a.values) for a in self.grid}
        sample = (
            {
                "n": self.n_samples,
                "seed": self.seed,
                "axes": {a.name: {a.distribution[0]: a.distribution[1]} for a in self.sample},
            }
            if self.sample
            else None
        )
        out = {
            "job": self.job.name,
            "title": self.title,
            "params": self.params,
            "codegen": self.codegen,
            "max_cases": self.max_cases,
            self.job.name: self.settings,
            "grid": grid,
        }
        if sample:
            out["sample"] = sample
        if self.plot:
            out["plot"] = self.plot
        return out

    @functools.cached_property
    def fingerprint(self) -> str:
        """SHA-256 of what decides the rows — job, parameters, codegen, settings and every case
        (not the title or the plot): equal for a resumable study."""
        data = {k: v for k, v in self.to_dict().items() if k not in ("title", "plot", "max_cases")}
        text = json.dumps({"spec": data, "cases": self.cases()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def context_key(self, values: Mapping[str, Any]) -> tuple:
        """The values of ``values`` that change the airship (parameter paths and the job's
        ``context_fields``), as a sorted tuple: cases with equal keys share one set-up."""
        return tuple(
            sorted(
                (k, v)
                for k, v in values.items()
                if k in self.job.context_fields or k in self.parameter_paths
            )
        )


def _params(build, where: str) -> AirshipParams:
    try:
        return build()
    except ParameterError as exc:
        raise InputError(f"{where}: {exc}") from None


def load_spec(path: str | Path) -> StudySpec:
    """Read the study spec of the TOML file ``path`` (module docstring); a ``params`` file name in
    it is relative to the spec's folder. Errors name the file and the key.

    Parameters
    ----------
    path : str or Path
        The spec file.

    Returns
    -------
    StudySpec
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))  # a BOM is not TOML's
    except FileNotFoundError:
        raise InputError(f"study spec not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the study spec: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    try:
        return StudySpec.from_dict(data, base_dir=path.parent)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
