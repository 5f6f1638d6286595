"""The README's generalization table from benchmarks/generalization.py's CSVs.

generalization.py summarises all the workspaces it ran at once. The README splits them
at a workspace seed: those the fixes were found on (0-7) and the held-out ones (8-15).
It also fills in families from a CSV measured on an earlier commit, where no change
since touches them (the 3D families, say). This prints that table from the CSVs, so
it is a command and not a hand count. A later CSV's run replaces an earlier one's for
the same family, workspace and episode seed. Per family, in generalization.py's
order, then overall, it prints the median and lower quartile of the delivered share
below and from `--split`. After the table comes the share of all particles in each
fate (socs_mj.analysis.fates), and the count of runs, goal reached, hard-cap ends and
crashes. The last line is JSON.

    python benchmarks/generalization_table.py PLANAR.csv 3D.csv [--split 8]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from socs_mj.analysis.fates import FATES
from socs_mj.analysis.sweep import markdown_table
from socs_mj.analysis.workspaces import FAMILIES

KEY = ("family", "workspace", "episode_seed")
NEEDED = (*KEY, "delivered_share", "particles_total", "reached_goal", "hard_cap", "crashed")
COUNTS = {fate: f"particles_{fate}" if fate == "delivered" else fate for fate in FATES}


def read_runs(paths: list[Path]) -> list[dict]:
    """The runs of all CSVs, a later CSV's replacing an earlier one's of the same key."""
    runs: dict[tuple, dict] = {}
    for path in paths:
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        if not rows or any(k not in rows[0] for k in NEEDED):
            raise ValueError(f"{path}: not a generalization.csv (no {', '.join(NEEDED)})")
        runs.update({tuple(row[k] for k in KEY): row for row in rows})
    return list(runs.values())


def quartiles(shares: list[float]) -> tuple[float | None, float | None]:
    """Median and lower quartile, as generalization.py computes them (None: no run)."""
    if not shares:
        return None, None
    return round(float(np.median(shares)), 3), round(float(np.percentile(shares, 25)), 3)


def table(runs: list[dict], split: int) -> list[dict]:
    """One row per family present, in FAMILIES' order, and one overall."""
    present = {run["family"] for run in runs}
    families = [f for f in FAMILIES if f in present] + sorted(present - set(FAMILIES))
    rows = []
    for name in [*families, "overall"]:
        group = [run for run in runs if name in ("overall", run["family"])]
        row = {"family": name}
        for label, held_out in (("below", False), ("from", True)):
            shares = [
                float(run["delivered_share"] or 0.0)
                for run in group
                if (int(run["workspace"]) >= split) == held_out
            ]
            row[f"median_{label}"], row[f"q1_{label}"] = quartiles(shares)
        rows.append(row)
    return rows


def fate_shares(runs: list[dict]) -> dict[str, float]:
    """Share of all particles in each fate (runs without the fate columns count 0)."""
    total = sum(int(run["particles_total"]) for run in runs)
    return {
        fate: round(sum(int(run.get(column) or 0) for run in runs) / max(total, 1), 3)
        for fate, column in COUNTS.items()
    }


def outcomes(runs: list[dict]) -> dict[str, int]:
    return {
        "runs": len(runs),
        "reached_goal": sum(run["reached_goal"] == "True" for run in runs),
        "hard_cap": sum(run["hard_cap"] == "True" for run in runs),
        "crashed": sum(run["crashed"] == "True" for run in runs),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", type=Path, nargs="+", help="generalization.csv files")
    parser.add_argument("--split", type=int, default=8, help="first held-out workspace seed")
    args = parser.parse_args(argv)
    try:
        runs = read_runs(args.csv)
    except (OSError, ValueError) as error:
        print(f"generalization_table: {error}", file=sys.stderr)
        return 2
    rows = table(runs, args.split)
    columns = ["family", "median_below", "q1_below", "median_from", "q1_from"]
    print(f"workspaces below {args.split} and from {args.split}:")
    print(markdown_table(rows, columns), end="")
    shares, counts = fate_shares(runs), outcomes(runs)
    print(markdown_table([shares], list(shares)), end="")
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    print(json.dumps({"families": rows, "fates": shares, **counts}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
