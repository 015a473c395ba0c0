"""Regenerate every PNG in ``docs/`` that the README shows, with the commands the README names.

Run from the repository root::

    python docs/make_figures.py            # rewrites docs/*.png
    python docs/make_figures.py --list     # prints the commands only

Each figure is drawn by the CLI command the README's gallery gives (run as ``python -m
cli.main``, headless, at the commands' default resolution); the paper case's figures are
``fuzzyrled simulate paper_case1``'s ``workspace.png``, ``time_series.png`` and ``energy.png``,
copied as ``docs/paper_case1_*.png``. The same code draws the same pictures: the rulesets and
the scenario are fixed and the simulation is deterministic.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: (arguments of ``fuzzyrled``, the PNG it writes): the README gallery's commands.
COMMANDS: tuple[tuple[list[str], str], ...] = tuple(
    (command.split(), made)
    for command, made in (
        ("plot rled_avoidance --out docs", "rled_avoidance_variables.png"),
        ("plot sugeno_linear --out docs", "sugeno_linear_variables.png"),
        (
            "surface rled_avoidance --n 201 --out docs/rled_avoidance_surface.png",
            "rled_avoidance_surface.png",
        ),
        (
            "show rled_avoidance --plot --out docs/rled_avoidance_table.png",
            "rled_avoidance_table.png",
        ),
        (
            "eval tipper --at service=3,food=8 --plot --out docs/tipper_rules.png",
            "tipper_rules.png",
        ),
        (
            "eval rled_avoidance --at d=-0.7,e=0.15 --plot --out docs/rled_avoidance_rules.png",
            "rled_avoidance_rules.png",
        ),
    )
)
#: The simulate command's figures and their names in docs/.
SIMULATION = {
    "workspace.png": "paper_case1_workspace.png",
    "time_series.png": "paper_case1_time_series.png",
    "energy.png": "paper_case1_energy.png",
}
#: The paper's claims' figures (``benchmarks/paper_claims.py --figures docs``).
CLAIMS = ("paper_case1_d_force.png", "paper_case1_coupling.png")
#: The studio's screenshot the README shows (``benchmarks/studio_screenshots.py``; it needs
#: Debian's chromium, so this script leaves it to that one).
STUDIO = ("studio_page.png",)


def fuzzyrled(args: list[str]) -> None:
    """Run ``fuzzyrled ARGS`` from the repository root (this checkout's code), headless."""
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    print("fuzzyrled " + " ".join(args), flush=True)
    subprocess.run([sys.executable, "-m", "cli.main", *args], cwd=ROOT, env=env, check=True)


def main() -> None:
    """Draw every figure (or, with ``--list``, print the commands)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print the commands only")
    options = parser.parse_args()
    if options.list:
        for args, _ in COMMANDS:
            print("fuzzyrled " + " ".join(args))
        print("fuzzyrled simulate paper_case1 --out TMP --no-animation  (then TMP/*.png -> docs/)")
        return
    for args, _ in COMMANDS:
        fuzzyrled([*args, "--force"])  # the pictures already in docs/ are this script's own
    with tempfile.TemporaryDirectory() as folder:
        fuzzyrled(["simulate", "paper_case1", "--out", folder, "--no-animation"])
        for made, name in SIMULATION.items():
            shutil.copyfile(Path(folder) / made, DOCS / name)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    claims = [sys.executable, str(ROOT / "benchmarks" / "paper_claims.py"), "--figures-only"]
    subprocess.run(claims, cwd=ROOT, env=env, check=True)
    written = [name for _, name in COMMANDS] + list(SIMULATION.values()) + list(CLAIMS)
    missing = [name for name in written if not (DOCS / name).is_file()]
    if missing:
        sys.exit(f"not written: {', '.join(missing)}")
    print(f"wrote {len(written)} figures in {DOCS}")


if __name__ == "__main__":
    main()
