"""``airship-casadi linearize``: A, B, E at trim points (one or a fuel sweep), along a named
scenario of the paper or along a trajectory file, exported to NPZ, MATLAB .mat or JSON."""

from __future__ import annotations

import argparse

from . import SUBCOMMANDS
from .options import (
    SCENARIO_CHOICES,
    codegen_switch,
    integer_at_least,
    names,
    one_line_errors,
    output_file,
    params_from_args,
    positive,
    refuse,
)
from .trim import add_trim_arguments, trims_from_args, wind_from_args

__all__ = ["register", "run"]


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "linearize",
            usage="airship-casadi linearize [options]",
            help=SUBCOMMANDS["linearize"],
            description="Linearise the airship (CasADi Jacobians of the model) at trim points, "
            "along a simulated scenario of the paper, or along a trajectory file: one written by "
            "`airship-casadi simulate` (.csv or .npz), or an NPZ with arrays t (N,), X (N, nx), "
            "U (N, nu) and optionally W (N, 6). SI units, rad in the files.",
        )
    )
    add_trim_arguments(p)
    g = p.add_argument_group("linearisation")
    src = g.add_mutually_exclusive_group()
    src.add_argument(
        "--scenario",
        choices=SCENARIO_CHOICES,
        default=None,
        help="linearise along this scenario's simulated fuel burn (the case's own model)",
    )
    src.add_argument(
        "--trajectory",
        default=None,
        metavar="FILE",
        help="linearise along this trajectory (.csv/.npz from simulate, or t/X/U arrays in .npz) "
        "instead of at trims",
    )
    g.add_argument("--case", default="Normal", help="case of --scenario (default 'Normal')")
    g.add_argument("--dt", type=positive, default=1.0, help="--scenario output step (s), default 1")
    g.add_argument(
        "--every",
        type=integer_at_least("--every", 1),
        default=1,
        metavar="K",
        help="with --scenario: linearise at every K-th sample (default 1)",
    )
    g.add_argument(
        "--frozen",
        action="store_true",
        help="trims and --trajectory: linearise the frozen-fuel model "
        "(default: the time-varying model, fuel states burning)",
    )
    g.add_argument(
        "--drop",
        type=names,
        default=(),
        metavar="GROUPS",
        help="states to drop for a reduced model: position, heading, fuel or state names, "
        "comma-separated",
    )
    g.add_argument(
        "--out",
        required=True,
        type=output_file(),
        metavar="FILE",
        help="output file: .npz, .mat or .json",
    )
    p.set_defaults(run=run)


def _linearize_file(lin, path: str):
    """Linearise along the trajectory file ``path``: the simulator's CSV/NPZ (a ``Trajectory``),
    or an NPZ of arrays ``t``, ``X``, ``U`` (and ``W``)."""
    import os
    import zipfile

    import numpy as np

    from ..errors import InputError
    from ..trajectory import load_trajectory

    if not os.path.isfile(path):
        what = "a folder" if os.path.isdir(path) else "no such file"
        raise InputError(f"cannot read trajectory {path!r}: {what}")
    if path.lower().endswith(".csv"):
        return lin.along_trajectory(load_trajectory(path))
    if not zipfile.is_zipfile(path):
        raise InputError(f"cannot read trajectory {path!r}: not an NPZ file (not a zip archive)")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"cannot read trajectory {path!r}: {exc}") from None
    if "_labels" in data:  # written by simulate
        return lin.along_trajectory(load_trajectory(path))
    missing = [k for k in ("t", "X", "U") if k not in data]
    if missing:
        nx, nu = lin.model.nx, lin.model.nu
        raise InputError(
            f"trajectory {path!r} lacks array(s) {missing}: it is neither a simulate output nor "
            f"arrays t (N,), X (N, {nx}), U (N, {nu})"
        )
    return lin.along(
        data["t"], data["X"], data["U"], data.get("W"), description=f"trajectory {path}"
    )


def run(args: argparse.Namespace) -> int:
    from ..cases.scenarios import linearize_case
    from ..errors import InputError
    from ..linearize import EXPORT_FORMATS, Linearizer, linearize_trims
    from ..model import AirshipModel

    if args.out.suffix.lower() not in EXPORT_FORMATS:
        raise InputError(f"--out must end in one of {list(EXPORT_FORMATS)}, got {str(args.out)!r}")
    scenario_only = ("case", "dt", "every")
    if args.scenario or args.trajectory:
        source = "--scenario" if args.scenario else "--trajectory"
        refuse(args, args.trim_options, f"states a trim, which {source} does not use")
    if not args.scenario:
        refuse(args, scenario_only, "only with --scenario")
    else:
        refuse(args, ("frozen",), "not with --scenario (each case has its own model)")
    status = 0
    if args.scenario:
        lm = linearize_case(
            args.scenario,
            args.case,
            params_from_args(args),
            dt=args.dt,
            every=args.every,
            codegen=codegen_switch(args),
        )
    elif args.trajectory:
        params = params_from_args(args)
        lin = Linearizer(
            AirshipModel(params, time_varying_mass=not args.frozen), codegen=codegen_switch(args)
        )
        lm = _linearize_file(lin, args.trajectory)
    else:
        params, result = trims_from_args(args)
        if not result.results:
            return 1
        status = 1 if result.failures else 0
        lin = Linearizer(
            AirshipModel(params, time_varying_mass=not args.frozen),
            codegen=codegen_switch(args),
            wind=wind_from_args(args),
        )
        lm = linearize_trims(result.results, lin)
    if args.drop:
        lm = lm.reduce(args.drop)
    path = lm.save(args.out)
    print(
        f"wrote {len(lm)} linearisation(s), {len(lm.state_names)} states {list(lm.state_names)}, "
        f"{len(lm.control_names)} controls, {len(lm.wind_names)} wind inputs -> {path}"
    )
    return status
