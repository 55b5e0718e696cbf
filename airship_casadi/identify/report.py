"""The files of a fit, written into a folder: fitted parameters, estimates, correlations, the
identifiability report, profiles and residual plots.

A converged fit writes ``fitted.toml``; one that did not converge writes
``fitted_NOT_CONVERGED.toml`` instead, and every table says so — nothing that looks final.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

from ..outputs import atomic_file, write_text
from .fit import IdentificationResult
from .uncertainty import Profile

__all__ = ["write_report", "residual_figure", "FITTED", "NOT_CONVERGED"]

#: File name of the fitted parameters of a converged fit.
FITTED = "fitted.toml"
#: File name of the parameters of a fit that did not converge.
NOT_CONVERGED = "fitted_NOT_CONVERGED.toml"


def residual_figure(result: IdentificationResult, flight: int, path: str | Path) -> Path:
    """Plot the weighted residuals ``(h + b − y)/σ`` of one log, channel by channel, against
    time, to ``path`` (PNG). Returns the path.

    Parameters
    ----------
    result : IdentificationResult
        The fit.
    flight : int
        Index of the log.
    path : str or Path
        The PNG file.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fl = result.problem.flights[flight]
    r = result.problem.weighted_residuals(result.w, flight)
    n = len(fl.channels)
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.3 * n + 1), sharex=True, squeeze=False)
    for i, c in enumerate(fl.channels):
        ax = axes[i, 0]
        ax.plot(fl.log.t, r[i], lw=0.5)
        ax.axhline(2, color="0.6", lw=0.5, ls="--")
        ax.axhline(-2, color="0.6", lw=0.5, ls="--")
        ax.set_ylabel(f"{c}\n(σ)", rotation=0, ha="right", va="center", fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    label = "" if result.converged else " — NOT CONVERGED"
    fig.suptitle(f"{fl.log.name}: weighted residuals, ±2σ dashed{label}", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)
    return path


def write_report(
    result: IdentificationResult,
    folder: str | Path,
    profiles: Sequence[Profile] = (),
    plots: bool = True,
) -> list[Path]:
    """Write the files of ``result`` into ``folder`` (e.g. an
    :class:`~airship_casadi.outputs.OutputFolder`'s staging path). Returns the paths written.

    Parameters
    ----------
    result : IdentificationResult
        The fit.
    folder : str or Path
        Where to write.
    profiles : sequence of Profile
        Profile likelihoods to tabulate (``profiles.csv``).
    plots : bool
        Write ``residuals_<k>.png`` for every log (Matplotlib).
    """
    folder = Path(folder)
    out = []
    name = FITTED if result.converged else NOT_CONVERGED
    result.params.save_toml(folder / name)
    out.append(folder / name)
    out.append(write_text(folder / "estimates.md", result.table()))
    with atomic_file(folder / "estimates.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["parameter", "start", "estimate", "std", "lower95", "upper95", "unit"])
        for i, n in enumerate(result.names):
            lo, hi = result.interval(n)
            values = (result.start[i], result.estimate[i], result.std[i], lo, hi)
            w.writerow([n, *(repr(float(v)) for v in values), result.units[i]])
    out.append(folder / "estimates.csv")
    with atomic_file(folder / "correlation.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["", *result.names])
        for n, row in zip(result.names, result.corr):
            w.writerow([n, *(f"{v:.6g}" for v in row)])
    out.append(folder / "correlation.csv")
    out.append(write_text(folder / "identifiability.md", result.identifiability.report()))
    summary = {
        "converged": result.converged,
        "solver": result.solver,
        "status": result.status,
        "iterations": result.iterations,
        "seconds": result.seconds,
        "cost": result.cost,
        "n_residuals": result.n_residuals,
        "sigma2": result.sigma2,
        "logs": [fl.log.name for fl in result.problem.flights],
        "rms_weighted_residuals": result.rms,
        "initial_states": result.initial_states,
    }
    out.append(write_text(folder / "summary.json", json.dumps(summary, indent=1) + "\n"))
    if profiles:
        with atomic_file(folder / "profiles.csv") as tmp, tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["parameter", "value", "delta_chi2", "status"])
            for pr in profiles:
                for v, d, s in zip(pr.values, pr.delta_chi2, pr.statuses):
                    w.writerow([pr.name, repr(float(v)), repr(float(d)), s])
        out.append(folder / "profiles.csv")
    if plots:
        for k in range(len(result.problem.flights)):
            out.append(residual_figure(result, k, folder / f"residuals_{k + 1}.png"))
    return out
