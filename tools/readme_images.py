"""Regenerate the pictures of the README (and of docs/model.md) from the project's own commands.

    python tools/readme_images.py

runs ``airship-casadi figures`` and ``airship-casadi ocp cruise`` into temporary folders and
copies the figures the README shows into ``docs/images/``. ``tests/docs/test_readme.py`` checks that
every picture the README shows is listed here and exists, so the two stay in step.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "images"

#: README picture -> (command producing it, the file it writes in its --out folder).
PICTURES: dict[str, tuple[list[str], str]] = {
    "fig02_thrust_attitude.png": (["figures"], "fig02_thrust_attitude.png"),
    "ocp_cruise_plan.png": (["ocp", "cruise"], "plan_vs_uncompensated.png"),
    "ocp_mass_trim.png": (["ocp", "mass-trim"], "mass_trim_vs_elevator.png"),  # docs/model.md
}


def main() -> int:
    IMAGES.mkdir(parents=True, exist_ok=True)
    runs: dict[tuple[str, ...], Path] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for picture, (command, produced) in PICTURES.items():
            key = tuple(command)
            if key not in runs:
                out = Path(tmp) / "-".join(command)
                subprocess.run(
                    [sys.executable, "-m", "airship_casadi", *command, "--out", str(out)],
                    check=True,
                    cwd=ROOT,
                )
                runs[key] = out
            shutil.copyfile(runs[key] / produced, IMAGES / picture)
            print(f"{IMAGES / picture} <- airship-casadi {' '.join(command)} ({produced})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
