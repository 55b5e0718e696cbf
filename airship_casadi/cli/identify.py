"""``airship-casadi identify``: fit free parameters to flight logs; write the fitted parameters,
the estimates ± σ, correlations, the identifiability report and residual plots into a folder."""

from __future__ import annotations

import argparse

from . import SUBCOMMANDS
from .options import (
    add_airship_arguments,
    add_codegen_argument,
    add_plots_argument,
    codegen_switch,
    names,
    one_line_errors,
    output_folder,
    params_from_args,
    positive,
)

__all__ = ["register", "run", "SOLVERS"]

#: The ``--solver`` choices (those of ``identify.problem.SOLVERS``, not imported at ``--help``).
SOLVERS = ("gauss-newton", "ipopt")


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "identify",
            usage="airship-casadi identify LOG... --free NAMES --out DIR [options]",
            help=SUBCOMMANDS["identify"],
            description="Output-error fit (multiple shooting, constrained Gauss-Newton or "
            "Ipopt) of the free parameters to one or more flight logs (.csv, .npz, .parquet; "
            "docs/identification.md). Writes fitted.toml (fitted_NOT_CONVERGED.toml if the fit "
            "did not converge), estimates.md/.csv, correlation.csv, identifiability.md, "
            "summary.json and residual plots. Exit 0 converged, 1 not converged (with "
            "--allow-partial), 2 error.",
        )
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="flight log files")
    add_airship_arguments(p)
    p.add_argument(
        "--free",
        type=names,
        required=True,
        metavar="NAMES",
        help="comma-separated parameters to estimate: aero coefficients (CX1 ... CN4), "
        "added_mass_u ... added_mass_r, burn_rate_<engine>, rigid_cm_x/y/z, "
        "tank_<tank>_x/y/z, bias_<channel>",
    )
    p.add_argument(
        "--out",
        required=True,
        type=output_folder,
        metavar="DIR",
        help="output folder (replaced whole)",
    )
    p.add_argument(
        "--noise",
        choices=("known", "estimated"),
        default="known",
        help="residual variance: the logged sensor noise (known, default) or from the residuals",
    )
    p.add_argument(
        "--fixed-initial",
        type=names,
        default=None,
        metavar="STATES",
        help="initial states held at the logs' initial_state (default the fuel/air masses; "
        "'all' for every state; 'none' to estimate all)",
    )
    p.add_argument(
        "--solver",
        choices=SOLVERS,
        default=SOLVERS[0],
        help="gauss-newton (default, the faster) or ipopt (Ipopt with the same Gauss-Newton "
        "Hessian and sensitivities; the same optimum)",
    )
    p.add_argument(
        "--interval", type=positive, default=5.0, metavar="S", help="shooting interval (s)"
    )
    p.add_argument(
        "--profile",
        type=names,
        default=(),
        metavar="NAMES",
        help="free parameters to compute the profile likelihood of (profiles.csv)",
    )
    p.add_argument(
        "--allow-partial",
        action="store_true",
        help="write the result of a fit that did not converge (labelled NOT_CONVERGED)",
    )
    add_codegen_argument(p)
    add_plots_argument(p, "the fitted parameters, the estimates and the reports")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..identify import identify, load_log
    from ..identify.report import write_report
    from ..outputs import OutputFolder

    params = params_from_args(args)
    logs = [load_log(path) for path in args.logs]
    fixed = args.fixed_initial
    if fixed == ("all",):
        fixed = "all"
    elif fixed == ("none",):
        fixed = ()
    result = identify(
        logs,
        params,
        args.free,
        fixed_initial=fixed,
        noise=args.noise,
        interval=args.interval,
        allow_partial=args.allow_partial,
        codegen=codegen_switch(args),
        solver=args.solver,
    )
    profiles = [result.profile(n) for n in args.profile]
    with OutputFolder(args.out) as out:
        write_report(result, out.path, profiles, plots=args.plots)
    print(result.table())
    print(result.identifiability.report())
    if not result.converged:
        print(f"NOT CONVERGED ({result.status}): results labelled partial in {args.out}")
        return 1
    print(f"written to {args.out}")
    return 0
