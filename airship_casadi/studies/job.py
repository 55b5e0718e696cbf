"""What a study job is: :class:`Job`, the base class of every kind of case a study runs.

A job turns one *case* — the values of the study's axes — into one row of outputs. It is told
everything as plain data (its settings table, the parameter set, the case's values), so a job
runs the same in this process, in a local worker process or on a Dask worker on another machine:
workers rebuild the model from the parameters, they are never sent CasADi Functions.

A job defines

* ``name`` (the spec's ``job = "..."`` and the name of its settings table), ``description``;
* its own axis fields (:meth:`Job.field`; parameter paths such as ``tank.x`` are common to all
  jobs, :mod:`~airship_casadi.studies.fields`), and which of them change the airship
  (``context_fields``);
* :meth:`Job.settings`, which checks its settings table; :meth:`Job.check_values`, which checks
  axis values before anything runs;
* :meth:`Job.prepare`, the per-airship set-up (models, trimmers, solvers: cached in each worker
  and reused by every case with the same airship), and :meth:`Job.run`, one case;
* ``outputs`` (the order of its output columns; others follow sorted), :meth:`Job.unit` of an
  output, :meth:`Job.has_output` (whether a name can be an output column, checked before a plot
  is asked for), and ``default_plot``, the output a two-axis study plots.

The registry of jobs is :mod:`airship_casadi.studies.jobs`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, ClassVar

from ..errors import InputError
from ..params import AirshipParams
from ..settings import CodegenLike
from ..wind.spec import field_from_parts, load_field
from .fields import Field

__all__ = ["Job", "settings_table", "names_list", "wind_field_setting", "wind_field_of"]


def settings_table(table: Any, where: str, defaults: Mapping[str, Any]) -> dict:
    """``table`` (a mapping, or None for an absent table) merged over ``defaults``; a key not in
    ``defaults`` is an :class:`~airship_casadi.errors.InputError` naming it (``where.key``).

    Parameters
    ----------
    table : mapping or None
        The settings as written in the spec.
    where : str
        The table's key in the spec, for messages.
    defaults : mapping
        Every allowed key and its default.

    Returns
    -------
    dict
    """
    if table is None:
        table = {}
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    unknown = sorted(set(table) - set(defaults))
    if unknown:
        raise InputError(f"{where}.{unknown[0]}: unknown key; keys are {sorted(defaults)}")
    return {**defaults, **table}


def names_list(value: Any, where: str, allowed: tuple[str, ...]) -> list[str]:
    """``value`` as a list of names out of ``allowed``, or an error naming ``where``.

    Parameters
    ----------
    value : Any
        A list of strings.
    where : str
        The spec key, for messages.
    allowed : tuple of str
        The names accepted (empty: any).

    Returns
    -------
    list of str
    """
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise InputError(f"{where} must be a list of names, got {value!r}")
    bad = [v for v in value if not isinstance(v, str) or (allowed and v not in allowed)]
    if bad:
        raise InputError(f"{where}: {bad[0]!r} is not one of {list(allowed)}")
    return list(value)


def wind_field_setting(value: Any, where: str) -> Any:
    """The wind-field setting ``value`` checked (parsed once, kept as written): None (none), a
    string — the inline form or a TOML file (:func:`airship_casadi.wind.spec.load_field`; the
    workers read the file too) — or a list of part tables as ``[[field]]`` holds them
    (:func:`~airship_casadi.wind.spec.field_from_parts`); an
    :class:`~airship_casadi.errors.InputError` naming ``where`` otherwise.

    Parameters
    ----------
    value : Any
        The setting as written in the spec.
    where : str
        The spec key, for messages.

    Returns
    -------
    None, str or list of dict
    """
    if value is not None and not isinstance(value, (str, list)):
        raise InputError(
            f"{where} must be a wind field: the inline form (a string), a TOML file name or a "
            f"list of part tables, got {value!r}"
        )
    try:
        wind_field_of(value)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    return value


def wind_field_of(value: Any):
    """The wind field of a setting checked by :func:`wind_field_setting`.

    Parameters
    ----------
    value : None, str or list of dict
        The setting.

    Returns
    -------
    WindField or None
        The field (:class:`~airship_casadi.wind.WindField`), None for None.
    """
    if value is None:
        return None
    return load_field(value) if isinstance(value, str) else field_from_parts(value)


class Job:
    """One kind of case a study runs (module docstring). Subclasses set the class attributes
    and override the methods; one instance serves every case and must be picklable.

    Examples
    --------
    >>> from airship_casadi.studies.jobs import get_job
    >>> job = get_job("modes")
    >>> job.field("fuel_fraction", job.settings({}, "modes", AirshipParams.as500())).unit
    '-'
    """

    #: The job's name: ``job = "<name>"`` in the spec, and its settings table ``[<name>]``.
    name: ClassVar[str] = ""
    #: One line on what a case computes.
    description: ClassVar[str] = ""
    #: The job's own axis fields by name (besides the parameter paths).
    fields: ClassVar[Mapping[str, Field]] = {}
    #: Job fields that change the airship itself: cases differing in them get their own
    #: :meth:`prepare` (as cases with different parameter paths do).
    context_fields: ClassVar[tuple[str, ...]] = ()
    #: Output columns in table order (outputs not listed follow, sorted).
    outputs: ClassVar[tuple[str, ...]] = ()
    #: The output a two-axis study plots by default.
    default_plot: ClassVar[str] = ""

    def field(self, name: str, settings: Mapping) -> Field | None:
        """The job field ``name`` under ``settings`` (its checked settings), or None if the job
        has no such field (it may then be a parameter path)."""
        return self.fields.get(name)

    def check_values(self, settings: Mapping, values: Mapping[str, Any]) -> None:
        """Raise :class:`~airship_casadi.errors.InputError` if the job-field ``values`` (name ->
        value, one case's or one axis value) are out of range under ``settings``."""

    def prepare(
        self,
        params: AirshipParams,
        settings: Mapping,
        codegen: CodegenLike,
        context: Mapping[str, Any],
    ) -> Any:
        """The per-airship set-up of the cases of ``params`` (with the ``context_fields`` values
        ``context``), under ``settings`` and the ``codegen`` switch; cached in the worker."""
        return params

    def run(self, prepared: Any, settings: Mapping, values: Mapping[str, Any]) -> dict:
        """One case: the outputs (name -> number, string, bool or None; SI units, rad) from the
        :meth:`prepare` result ``prepared``, ``settings`` and the case's job-field ``values``."""
        raise NotImplementedError(f"job {self.name!r} does not define run()")

    def unit(self, output: str) -> str:
        """SI unit of the output column ``output`` (``""`` if dimensionless or unknown)."""
        return ""

    def default_settings(self, table: Any) -> dict:
        """The defaults of the job's settings (for the settings ``table`` as written, which may
        choose among sets of defaults, as the ``ocp`` job's ``problem`` does)."""
        return {}

    def settings(self, table: Any, where: str, params: AirshipParams) -> dict:
        """Check the job's settings ``table`` (the spec's table ``where``; None if absent) for
        the base airship ``params``; returns them complete with defaults, as plain data."""
        return settings_table(table, where, self.default_settings(table))

    def unused_settings(
        self, settings: Mapping, given: Iterable[str], axes: Mapping[str, Sequence]
    ) -> dict[str, str]:
        """The settings the spec gave (``given``: keys of the job's table) that no case would
        use under the checked ``settings``, with the reason (a spec naming one is refused rather
        than silently ignored); ``axes`` maps each axis name to its values. Default: none."""
        return {}

    def has_output(self, name: str, settings: Mapping) -> bool:
        """Whether ``name`` can be an output column of this job under ``settings`` (its checked
        settings): the spec's ``plot.value`` is checked with it before any case runs."""
        return name in self.outputs
