"""``airship-casadi export TARGET``: write the airship in a form other tools load.

``export fmu``: a Functional Mock-up Unit (FMI 2.0 or 3.0; model exchange, co-simulation or
both) with the model's C code and a binary for this platform (``docs/fmi.md``).

``export controller --kind KIND``: a controller of the cruise as dependency-free C with the plant
and a closed-loop harness (:mod:`airship_casadi.control.c_export`, ``docs/control.md``).

Each target is one :class:`Exporter` in :data:`EXPORTERS` (its options and its run function);
a new target is one more entry there.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

from ..control.defaults import EXPORT_KINDS as CONTROLLER_KINDS
from ..control.defaults import PLANT_STEP
from . import SUBCOMMANDS
from .options import (
    add_airship_arguments,
    one_line_errors,
    output_file,
    output_folder,
    params_from_args,
    positive,
)

__all__ = ["register", "Exporter", "EXPORTERS", "run_fmu", "run_controller"]


@dataclass(frozen=True)
class Exporter:
    """One ``export`` target.

    Parameters
    ----------
    help : str
        One line for ``export --help``.
    description : str
        The paragraph of ``export TARGET --help``.
    arguments : callable
        ``arguments(parser)`` adds the target's options.
    run : callable
        ``run(args) -> int`` writes the export; returns the exit status.
    """

    help: str
    description: str
    arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def _fmu_arguments(p: argparse.ArgumentParser) -> None:
    add_airship_arguments(p)
    p.add_argument(
        "--out",
        required=True,
        type=output_file(".fmu"),
        metavar="FILE.fmu",
        help="the FMU to write",
    )
    p.add_argument(
        "--fmi-version",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI version: 2 (FMI 2.0, default) or 3 (FMI 3.0)",
    )
    p.add_argument(
        "--kind",
        choices=("model-exchange", "co-simulation", "both"),
        default="both",
        help="model exchange (the importer integrates), co-simulation (RK4 inside the FMU, "
        "sub-step the parameter rk4_max_step) or both (default)",
    )
    p.add_argument(
        "--sources-only",
        action="store_true",
        help="leave the binary out (no C compiler needed): the FMU's sources/ build it",
    )


def run_fmu(args: argparse.Namespace) -> int:
    """Write the FMU the options of ``args`` ask for and print one line saying what it holds.

    Parameters
    ----------
    args : argparse.Namespace
        ``params``, ``aero_reading``, ``out``, ``fmi_version``, ``kind``, ``sources_only``.

    Returns
    -------
    int
        0.
    """
    from ..fmi import FmuInterface, export_fmu
    from ..model import AirshipModel

    params = params_from_args(args)
    model = AirshipModel(params)
    path = export_fmu(
        model,
        args.out,
        fmi_version=args.fmi_version,
        kind=args.kind,
        sources_only=args.sources_only,
    )
    sizes = FmuInterface(model).sizes
    binary = "sources only, no binary" if args.sources_only else "binary for this platform"
    kind = {"both": "model exchange and co-simulation"}.get(args.kind, args.kind)
    print(
        f"wrote {path}: FMI {args.fmi_version}.0 {kind.replace('-', ' ')}, {sizes['nx']} states, "
        f"{sizes['nv']} inputs, {sizes['ny']} derived outputs, {sizes['np']} tunable "
        f"parameters ({binary})"
    )
    return 0


def _controller_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--kind",
        choices=CONTROLLER_KINDS,
        default=CONTROLLER_KINDS[0],
        help=f"the controller (default {CONTROLLER_KINDS[0]})",
    )
    p.add_argument(
        "--out",
        required=True,
        type=output_folder,
        metavar="DIR",
        help="the folder to write (replaced as a whole)",
    )
    from ..control.defaults import DEFAULT_TS

    p.add_argument(
        "--ts",
        type=positive,
        default=DEFAULT_TS,
        help=f"sample time of the controller (s), default {DEFAULT_TS:g}",
    )
    from ..control.defaults import DEFAULT_HORIZON

    p.add_argument(
        "--horizon",
        type=positive,
        default=None,
        help=f"prediction horizon of nmpc-rti (s), default {DEFAULT_HORIZON:g}",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="length of the harness's flight (s), default the cruise's (about half the tank)",
    )
    p.add_argument(
        "--plant-step",
        type=positive,
        default=PLANT_STEP,
        help=f"largest RK4 step of the harness's plant (s), default {PLANT_STEP:g}",
    )


def run_controller(args: argparse.Namespace) -> int:
    """Write the C export of the controller ``args.kind`` of the cruise task and print one line.

    Parameters
    ----------
    args : argparse.Namespace
        ``kind``, ``out``, ``ts``, ``horizon``, ``duration``, ``plant_step``.

    Returns
    -------
    int
        0.
    """
    from ..cases.cruise import CRUISE_DURATION, cruise_task
    from ..control.c_export import export_controller
    from ..control.defaults import DEFAULT_HORIZON
    from ..errors import InputError

    if args.horizon is not None and args.kind != "nmpc-rti":
        raise InputError(f"--horizon applies to --kind nmpc-rti only, not to {args.kind}")
    if args.duration is None:
        args.duration = CRUISE_DURATION
    task = cruise_task(duration=args.duration)
    path = export_controller(
        task,
        args.kind,
        args.out,
        ts=args.ts,
        horizon=DEFAULT_HORIZON if args.horizon is None else args.horizon,
        plant_step=args.plant_step,
    )
    print(
        f"wrote {path}: the {args.kind} step in C with the RK4 plant and a closed-loop harness "
        f"({round(args.duration / args.ts)} samples); build with 'make -C {path}'"
    )
    return 0


#: The export targets, by sub-command name.
EXPORTERS: dict[str, Exporter] = {
    "fmu": Exporter(
        help="a Functional Mock-up Unit (FMI 2.0/3.0) for other simulators",
        description="Write the airship as an FMU: the model's C code generated by CasADi, a C "
        "interface for FMI model exchange and/or co-simulation, a binary compiled with the "
        "system C compiler ($CC or cc) and the sources to rebuild it (docs/fmi.md).",
        arguments=_fmu_arguments,
        run=run_fmu,
    ),
    "controller": Exporter(
        help="a controller of the cruise as dependency-free C, with the plant and a harness",
        description="Write a controller of the cruise as C99 sources needing only libm: the "
        "controller step (state estimate and time in, commands out, no allocation; for nmpc-rti "
        "its preparation and feedback apart, the QP solver qrqp in plain C), the burning "
        "model's RK4 step for software-in-the-loop, a closed-loop harness and a Makefile "
        "(docs/control.md).",
        arguments=_controller_arguments,
        run=run_controller,
    ),
}


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "export",
            help=SUBCOMMANDS["export"],
            description="Export the airship for other tools; 'export TARGET --help' lists "
            "the options of each target.",
        )
    )
    targets = p.add_subparsers(dest="target", metavar="TARGET")
    targets.required = True
    for name, exporter in EXPORTERS.items():
        q = one_line_errors(
            targets.add_parser(name, help=exporter.help, description=exporter.description)
        )
        exporter.arguments(q)
        q.set_defaults(run=exporter.run)
