"""Option helpers shared by the subcommands: typed values, the ``--codegen`` switch and one-line
errors."""

from __future__ import annotations

import argparse
import sys

__all__ = [
    "SCENARIO_CHOICES",
    "names",
    "record_given",
    "refuse",
    "given",
    "add_airship_arguments",
    "params_from_args",
    "one_line_errors",
    "number",
    "positive",
    "numbers",
    "integer_at_least",
    "workers_option",
    "named_value",
    "CODEGEN_CHOICES",
    "add_codegen_argument",
    "codegen_switch",
    "within_run",
    "once",
    "output_file",
    "output_folder",
    "PLOT_SUFFIXES",
    "wind_field",
    "add_wind_field_argument",
    "WIND_FIELD_HELP",
]


#: The names of :data:`airship_casadi.cases.scenarios.SCENARIO_NAMES`, written here so that
#: building the
#: parser does not import the model (``tests/cli/test_cli_startup.py`` holds the two equal).
SCENARIO_CHOICES: tuple[str, ...] = ("thrust", "elevator", "gust", "empty")


def one_line_errors(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` report a bad option as one line on stderr and exit with status 2 (no usage
    dump)."""

    def error(message: str):
        if message.endswith("expected one argument"):  # e.g. --altitude -1e3: read as an option
            option = message.split()[1].rstrip(":")
            message += f" (none given; write a value that starts with '-' as {option}=VALUE)"
        print(f"{parser.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)

    parser.error = error  # type: ignore[method-assign]
    return parser


def number(text: str) -> float:
    """A finite real number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite number > 0."""
    value = number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def numbers(count: int):
    """A comma-separated list of exactly ``count`` finite numbers."""

    def parse(text: str) -> list[float]:
        parts = text.split(",")
        if len(parts) != count:
            raise argparse.ArgumentTypeError(
                f"must be {count} comma-separated numbers, got {text!r}"
            )
        return [number(p) for p in parts]

    return parse


def integer_at_least(option: str, minimum: int, maximum: int | None = None, why: str = ""):
    """An argparse type: an integer >= ``minimum`` (and <= ``maximum``, ``why`` saying why) for
    ``option``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = minimum - 1
        if n < minimum or (maximum is not None and n > maximum):
            rng = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]{why}"
            raise argparse.ArgumentTypeError(f"{option} needs an integer {rng}, got {text!r}")
        return n

    return parse


def workers_option(option: str = "--workers"):
    """An argparse type: a number of worker processes, 1 to four per core (each holds a model
    and its solver: more would only share the cores and fill the memory)."""
    import os

    cores = os.cpu_count() or 1
    return integer_at_least(option, 1, 4 * cores, f" (four per core, {cores} cores)")


def named_value(unit: str, timed: bool = False):
    """An argparse type: ``NAME=VALUE`` (``VALUE`` in ``unit``) as ``(name, value)``; with
    ``timed``, ``NAME=VALUE[@T]`` as ``(name, value, T or None)`` (``T`` in s). The name is
    checked later, against the airship's layout."""
    form = f"NAME={unit.upper()}" + ("[@T]" if timed else "")

    def parse(text: str):
        name, sep, rest = text.partition("=")
        value, at, when = rest.partition("@")
        if not sep or not name.strip() or (at and not timed):
            raise argparse.ArgumentTypeError(f"expected {form}, got {text!r}")
        try:
            parsed = (name.strip(), number(value), number(when) if at else None)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"expected {form} with numbers, got {text!r}"
            ) from None
        return parsed if timed else parsed[:2]

    return parse


def record_given(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` and its subcommands' parsers remember which options the command line gave
    (not their defaults), for :func:`refuse`: each option's action records its option string
    when argparse calls it."""
    for action in parser._actions:  # argparse has no public hook for "was it given"
        if isinstance(action, argparse._SubParsersAction):
            for subparser in set(action.choices.values()):
                record_given(subparser)
        elif action.option_strings and not isinstance(action, argparse._HelpAction):
            action.__class__ = _recording(type(action))
    return parser


def _recording(cls):
    """A subclass of the argparse action class ``cls`` that records the option it was called as."""
    if getattr(cls, "_records", False):
        return cls

    class Recording(cls):
        _records = True

        def __call__(self, parser, namespace, values, option_string=None):
            given = namespace.__dict__.setdefault("_given", {})
            given[self.dest] = option_string
            super().__call__(parser, namespace, values, option_string)

    Recording.__name__ = f"Recording{cls.__name__}"
    return Recording


def given(args, dest: str) -> bool:
    """Whether the option of the argparse destination ``dest`` was given on the command line
    (:func:`record_given`), not left at its default."""
    return dest in getattr(args, "_given", {})


def refuse(args, dests, why: str) -> None:
    """A one-line :class:`~airship_casadi.errors.InputError` if any option of ``dests`` (argparse
    destinations) was given on the command line: ``"--duration, --thrust: <why>"``."""
    from ..errors import InputError

    recorded = getattr(args, "_given", {})
    named = [recorded[d] for d in dests if d in recorded]
    if named:
        raise InputError(f"{', '.join(named)}: {why}")


def names(text: str) -> tuple[str, ...]:
    """A comma-separated list of names (blanks dropped); checked later against a layout."""
    return tuple(n.strip() for n in text.split(",") if n.strip())


def add_plots_argument(p, what: str) -> None:
    """``--no-plots`` (``args.plots`` false): ``what`` is written without drawing a figure (and
    without importing Matplotlib)."""
    p.add_argument(
        "--no-plots",
        dest="plots",
        action="store_false",
        help=f"write {what} only: no figure is drawn",
    )


def add_airship_arguments(group) -> None:
    """``--params FILE`` and ``--aero-reading {figures,printed}`` (the latter for the built-in
    AS500 only: a parameter file states its own coefficients)."""
    group.add_argument(
        "--params",
        default=None,
        metavar="FILE.toml",
        help="airship parameter TOML file, or a built-in airship by name, in any case: AS500 "
        "(the default) or an example parameter set (as500_two_tanks, as500_ballonets, "
        "as500_twin; docs/model.md)",
    )
    group.add_argument(
        "--aero-reading",
        choices=("figures", "printed"),
        default=None,
        help="sign reading of Eq. (42) for the built-in AS500 (default 'figures'; see "
        "docs/sign_study.md); a --params file states its own coefficients",
    )


def wind_field(text: str):
    """``--wind-field SPEC``: the field of a TOML file or of the inline form
    ``TYPE(key=value, ...) + ...`` (:func:`~airship_casadi.wind.spec.load_field`; a one-line
    error naming the part and the key otherwise)."""
    from ..errors import InputError
    from ..wind.spec import load_field

    try:
        return load_field(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: What ``--wind-field`` takes (the types and keys are listed by ``simulate --help``).
WIND_FIELD_HELP = (
    "a wind field W(p, t): a TOML file or the inline form TYPE(key=value, ...) + ... "
    "(types and keys: 'airship-casadi simulate --help'; docs/wind.md)"
)


def add_wind_field_argument(group, what: str = "") -> None:
    """``--wind-field SPEC`` (:func:`wind_field`; dest ``wind_field``, default None), its help
    :data:`WIND_FIELD_HELP` followed by ``what`` (how the command uses the field)."""
    group.add_argument(
        "--wind-field",
        type=wind_field,
        default=None,
        metavar="SPEC",
        help=WIND_FIELD_HELP + (f"; {what}" if what else ""),
    )


#: The name of the built-in airship (:meth:`~airship_casadi.params.AirshipParams.as500`) for
#: ``--params``.
_BUILT_IN = "AS500"


def params_from_args(args):
    """The airship the ``--params``/``--aero-reading`` options of ``args`` select (``--params``:
    a TOML file, or, when no such file exists, a built-in name in any case: ``AS500`` or one of
    :data:`~airship_casadi.params.EXAMPLES`)."""
    import os

    from ..errors import InputError
    from ..params import EXAMPLES, AirshipParams

    if args.params is not None and not args.params.strip():
        raise InputError(
            f"--params: empty; give a TOML file or a built-in airship ({_BUILT_IN}, "
            f"{', '.join(EXAMPLES)})"
        )
    name = (args.params or _BUILT_IN).lower()
    if args.params and os.path.exists(args.params):
        name = None  # a file, even one named like a built-in airship
    if name == _BUILT_IN.lower():
        return AirshipParams.as500(args.aero_reading or "figures")
    if args.aero_reading is not None:
        raise InputError(
            "--aero-reading applies to the built-in AS500; a --params file states its own "
            'coefficients (write [aero] reading = "printed" in the file instead)'
        )
    if name in EXAMPLES:
        return AirshipParams.example(name)
    if not args.params.lower().endswith(".toml"):
        raise InputError(
            f"--params {args.params!r}: no such file, nor a built-in airship "
            f"({', '.join((_BUILT_IN, *EXAMPLES))})"
        )
    return AirshipParams.load_toml(args.params)


#: ``--codegen`` values and the :mod:`airship_casadi.codegen` switch each stands for.
CODEGEN_CHOICES = {"off": False, "on": True, "auto": "auto"}


def add_codegen_argument(parser) -> None:
    """The ``--codegen {off,on,auto}`` option (``args.codegen`` is then ``False``, ``True`` or
    ``"auto"``)."""
    parser.add_argument(
        "--codegen",
        choices=tuple(CODEGEN_CHOICES),
        default="off",
        help="compile the model's functions to C with the system compiler (cached on disk, "
        "$AIRSHIP_CASADI_CACHE): off (default, CasADi's SX virtual machine), on (fail "
        "without a working compiler) or auto (compile if possible, else fall back)",
    )


def codegen_switch(args) -> bool | str:
    """The code-generation switch the ``--codegen`` option of ``args`` selects."""
    return CODEGEN_CHOICES[args.codegen]


def within_run(
    option: str, what: str, t: float, end: float, end_option: str, end_open: bool = False
) -> None:
    """Refuse a time ``t`` (s) given by ``option`` outside the run ``[0, end]`` (``end_open``:
    ``[0, end)``, for an event that would begin as the run ends), naming the option that sets
    the end: ``"--gust: the gust's start (600 s) lies outside the run [0, 100) s (--duration)"``."""
    from ..errors import InputError

    if not (0.0 <= t < end if end_open else 0.0 <= t <= end):
        raise InputError(
            f"{option}: {what} ({t:g} s) lies outside the run [0, {end:g}"
            f"{')' if end_open else ']'} s ({end_option})"
        )


#: File name endings a figure may be written with (Matplotlib's formats); none means PNG.
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff")


def output_file(*suffixes: str, optional_suffix: bool = False):
    """An argparse type: an output file path, checked before anything runs
    (:func:`~airship_casadi.outputs.check_output`): not a folder, its parent a writable folder,
    and ending in one of ``suffixes`` (any case; none allowed with ``optional_suffix``)."""
    from pathlib import Path

    def parse(text: str) -> Path:
        from ..errors import InputError
        from ..outputs import check_output

        path = Path(text)
        ending = path.suffix.lower()
        if suffixes and ending not in suffixes and not (optional_suffix and not ending):
            raise argparse.ArgumentTypeError(
                f"must end in one of {', '.join(suffixes)}, got {text!r}"
            )
        try:
            return check_output(path)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parse


def output_folder(text: str):
    """An argparse type: an output folder (replaced as a whole), checked before anything runs
    (:func:`~airship_casadi.outputs.check_output`)."""
    from pathlib import Path

    from ..errors import InputError
    from ..outputs import check_output

    try:
        return check_output(Path(text), folder=True)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def once(option: str, values) -> None:
    """Refuse a value given twice to ``option`` (a repeated option or a list): it would be run
    and counted twice, or the last would silently win."""
    from ..errors import InputError

    values = list(values)
    twice = sorted({str(v) for v in values if values.count(v) > 1})
    if twice:
        raise InputError(f"{option}: {', '.join(twice)} given twice; name each once")
