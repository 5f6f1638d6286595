"""The README's generalization table from benchmarks/generalization.py's CSVs.

generalization.py summarises all the workspaces it ran at once. The README splits them
at a workspace seed: those the fixes were found on (0-7) and the held-out ones (8-15).
It also fills in families from a CSV measured on an earlier commit, where no change
since touches them (the 3D families, say). This prints that table from the CSVs, so
it is a command and not a hand count. A later CSV's run replaces an earlier one's for
the same family, workspace and episode seed. Per family, in generalization.py's
order, then overall, it prints the median and lower quartile of the delivered share
below and from `--split`. After the table comes the share of all particles in each
fate (socs_mj.analysis.fates), then the runs, the share reaching the goal, hard-cap
ends and crashes, all as generalization.py's `figures` and `losses` count them. The
last line is JSON.

    python benchmarks/generalization_table.py PLANAR.csv 3D.csv [--split 8]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from generalization import figures, losses  # (beside this file)

from socs_mj.analysis.sweep import markdown_table
from socs_mj.analysis.workspaces import FAMILIES

KEY = ("family", "workspace", "episode_seed")
FLAGS = ("crashed", "reached_goal", "hard_cap")  # written as True / False


def read_runs(paths: list[Path]) -> list[dict]:
    """The runs of all CSVs, typed as generalization.py's rows, a later CSV's replacing
    an earlier one's of the same key."""
    runs: dict[tuple, dict] = {}
    for path in paths:
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        needed = (*KEY, "delivered_share", "particles_total", *FLAGS)
        if not rows or any(k not in rows[0] for k in needed):
            raise ValueError(f"{path}: not a generalization.csv (no {', '.join(needed)})")
        runs.update({tuple(row[k] for k in KEY): typed(row) for row in rows})
    return list(runs.values())


def typed(row: dict) -> dict:
    """A CSV row with the types generalization.py's figures and losses read."""
    return {
        **row,
        **{flag: row[flag] == "True" for flag in FLAGS},
        "delivered_share": float(row["delivered_share"] or 0.0),
        "particles_total": int(row["particles_total"]),
    }


def table(runs: list[dict], split: int) -> list[dict]:
    """One row per family present, in FAMILIES' order, and one overall: the median and
    lower quartile of the delivered share below and from `split` (None: no run)."""
    present = {run["family"] for run in runs}
    families = [f for f in FAMILIES if f in present] + sorted(present - set(FAMILIES))
    rows = []
    for name in [*families, "overall"]:
        group = [run for run in runs if name in ("overall", run["family"])]
        row = {"family": name}
        for label, held_out in (("below", False), ("from", True)):
            half = [run for run in group if (int(run["workspace"]) >= split) == held_out]
            line = figures(half, name) if half else {}
            for column, figure in (("median", "delivered_median"), ("q1", "delivered_q1")):
                value = line.get(figure)
                row[f"{column}_{label}"] = None if value is None else round(value, 3)
        rows.append(row)
    return rows


def fate_shares(runs: list[dict]) -> dict[str, float]:
    """Share of all particles in each fate: delivered, then generalization.py's losses."""
    total = max(sum(run["particles_total"] for run in runs), 1)
    delivered = sum(int(run.get("particles_delivered") or 0) for run in runs) / total
    shares = {"delivered": delivered, **losses(runs, "overall")}
    shares.pop("family")
    return {fate: round(share, 3) for fate, share in shares.items()}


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
    shares = fate_shares(runs)
    overall = figures(runs, "overall")
    counts = {k: overall[k] for k in ("runs", "reached_goal", "hard_cap", "crashes")}
    print(markdown_table([shares], list(shares)), end="")
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    print(json.dumps({"families": rows, "fates": shares, **counts}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
