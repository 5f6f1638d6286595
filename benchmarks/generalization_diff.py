"""Paired comparison of two generalization runs: did a change help, or is it noise?

Eight workspaces a family make a noisy median: a rule most runs never reach moves a
family's median delivered share by 0.1 either way. Both CSVs (benchmarks/
generalization.py's generalization.csv) hold the same workspaces, so each run of NEW
is paired with the run of BASE on the same family, workspace and episode seed, and
the per-pair differences of delivered share are summarised: per family and overall,
the pairs, how many NEW won, lost or tied, the median and mean difference, and a
bootstrap 95% confidence interval of the mean (socs_mj.analysis.sweep.describe). An
interval that straddles 0 is no evidence either way. The last line is JSON.

    python benchmarks/generalization_diff.py BASE.csv NEW.csv
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from socs_mj.analysis.sweep import describe, markdown_table

KEY = ("family", "workspace", "episode_seed")
COLUMNS = ["family", "pairs", "wins", "losses", "ties", "median", "mean", "ci_low", "ci_high"]


def read_shares(path: Path) -> dict[tuple, float]:
    """Delivered share per (family, workspace, episode seed) of one CSV."""
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows or any(k not in rows[0] for k in (*KEY, "delivered_share")):
        raise ValueError(f"{path}: not a generalization.csv (no {', '.join(KEY)}, delivered_share)")
    return {tuple(row[k] for k in KEY): float(row["delivered_share"] or 0.0) for row in rows}


def compare(base: dict[tuple, float], new: dict[tuple, float]) -> list[dict]:
    """One row per family, in BASE's order, and one for all pairs."""
    pairs = [(key[0], new[key] - base[key]) for key in base if key in new]
    if not pairs:
        raise ValueError("the two CSVs share no workspace")
    families = list(dict.fromkeys(family for family, _ in pairs))
    groups = [(f, [d for family, d in pairs if family == f]) for f in families]
    return [summary(name, diffs) for name, diffs in [*groups, ("overall", [d for _, d in pairs])]]


def summary(family: str, diffs: list[float]) -> dict:
    stats = describe(diffs)
    return {
        "family": family,
        "pairs": stats.n,
        "wins": sum(d > 0 for d in diffs),
        "losses": sum(d < 0 for d in diffs),
        "ties": sum(d == 0 for d in diffs),
        "median": stats.median,
        "mean": stats.mean,
        "ci_low": float(stats.ci_low),
        "ci_high": float(stats.ci_high),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=Path, help="generalization.csv of the code before")
    parser.add_argument("new", type=Path, help="generalization.csv of the code after")
    args = parser.parse_args(argv)
    try:
        rows = compare(read_shares(args.base), read_shares(args.new))
    except (OSError, ValueError) as error:
        print(f"generalization_diff: {error}", file=sys.stderr)
        return 2
    print(markdown_table(rows, COLUMNS), end="")
    print(json.dumps({row["family"]: row for row in rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
