"""Generalization: the flock on workspaces nobody tuned for.

Generates K workspaces per family (`socs generate FAMILY --seed F..F+K-1`, F = --first,
default 0) and runs each once per episode seed (--episode-seed: 0, or a list such as
0,1 or 0-1) through socs_mj.analysis.sweep.execute, every controller key at its
default. One seed is noisy: the same code at episode seed 1 against seed 0 moved
family medians by up to 0.3 (`open_3d` 0.532 to 0.225 on workspaces 0-7), and paired
family means by up to 0.21 with intervals that exclude 0. A run that raises is kept
as a row marked `crashed` (it counts as not reaching the goal and delivering
nothing), so one crash does not end the sweep.

Prints, per family and overall: runs, the share that reaches the goal, the median and
lower-quartile delivered share (particles_delivered / particles_total), runs that end at
the hard cap (finish_time_s >= 2 T_max without reaching the goal), crashes, and
stuck_events (summed, 0 where the summary has no such key). Writes, into --out,
generalization.csv (one row per run) and worst.png (the run picture of each family's
worst run that did not crash: lowest delivered share, then not at the goal, then
latest; re-run and drawn with socs_mj.analysis.plots). The last line printed is one
JSON object with the per-family and overall figures and the wall time. A second table
gives, per family, the share of all particles not delivered by where they ended
(socs_mj.analysis.fates: lost after the cage collected them, left at walls and
obstacles, never sensed, sensed but not collected), and the CSV has their counts per
run. A third gives the delivered share of the particles of each placement of clusters
the generator uses (socs_mj.analysis.workspaces.placements: in the open, against a
wall, in a corner, against an obstacle, inside a U pocket), and what share of all
particles that placement held; the CSV has the counts per run. A family's median
cannot rise far above what its placements deliver.

    MUJOCO_GL=disable python benchmarks/generalization.py [--per-family 8] [--jobs 2]
        [--families open,rooms] [--first 0] [--episode-seed 0,1] [--out runs/generalization]

`--first 8` runs workspaces the default run never shows: check a change there, on
workspaces not looked at while making it, before trusting its figures on 0..7.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from socs_mj.analysis.fates import FATES, particle_fates  # noqa: E402
from socs_mj.analysis.plots import RunPicture, draw_run  # noqa: E402
from socs_mj.analysis.sweep import Run, episode_result, execute, markdown_table, write_csv  # noqa: E402
from socs_mj.analysis.workspaces import FAMILIES, PLACEMENTS, generate, placements  # noqa: E402
from socs_mj.config import parse_scenario  # noqa: E402
from socs_mj.env.rollout import run_episode  # noqa: E402

COLUMNS = [
    "family",
    "workspace",
    "episode_seed",
    "crashed",
    "error",
    "reached_goal",
    "hard_cap",
    "finish_time_s",
    "t_max",
    "particles_total",
    "particles_delivered",
    "delivered_share",
    "particles_collected",
    "robots_used",
    "net_score",
    "temporary_goals",
    "path_length_m",
    "exploit_switch_time_s",
    "exploit_reason",
    "stuck_events",
]
LOSSES = list(FATES[1:])  # where the particles not delivered ended (socs_mj.analysis.fates)
COLUMNS += LOSSES
PLACED = [f"{what}_{kind}" for kind in PLACEMENTS for what in ("particles", "delivered")]
COLUMNS += PLACED  # how many particles each placement of clusters held, and delivered
TABLE = ["family", "runs", "reached_goal", "delivered_median", "delivered_q1"]
TABLE += ["hard_cap", "crashes", "stuck_events"]


def workspace_runs(
    families: list[str], per_family: int, episode_seeds: list[int], first: int = 0
) -> list[Run]:
    """Workspaces first..first+per_family-1 of each family, each at every episode seed,
    with the placement of each of its clusters."""
    runs = []
    for family in families:
        for seed in range(first, first + per_family):
            scenario = parse_scenario(generate(family, seed), f"{family}-{seed}.toml")
            kinds = tuple(placements(family, seed))  # the draw generate just made
            values = (("family", family), ("workspace", seed), ("placements", kinds))
            runs += [Run(scenario, episode, values=values) for episode in episode_seeds]
    return runs


def seed_list(text: str) -> list[int]:
    """`0`, `0,1` or `0-3` as a list of episode seeds."""
    seeds = []
    for part in text.split(","):
        low, _, high = part.strip().partition("-")
        seeds += range(int(low), int(high or low) + 1)
    if not seeds or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"not a list of seeds from 0: {text!r}")
    return seeds


def guarded_row(run: Run) -> dict:
    """The run's row, or a row marking its crash, so that one crash does not end the sweep."""
    scenario = run.scenario
    base = {**dict(run.values), "episode_seed": run.seed, "t_max": scenario.supervisor.t_max}
    base["particles_total"] = scenario.particles_total
    try:
        row = fated_row(run)
    except Exception as error:  # any failure of one run is a result, not the end of the sweep
        crash = {"crashed": True, "error": f"{type(error).__name__}: {error}"[:300]}
        return {**base, **crash, "reached_goal": False, "particles_delivered": 0}
    return {**base, **row, "crashed": False, "error": ""}


def fated_row(run: Run) -> dict:
    """The run's summary fields, where its particles ended, and what it delivered of
    each placement of clusters."""
    result = episode_result(run)
    placed = placed_counts(result, dict(run.values)["placements"])
    return {**result.summary, **particle_fates(result), **placed}


def placed_counts(result, kinds: list[str]) -> dict:
    """Particles, and delivered ones, per placement of the cluster they started in
    (`kinds`, one per cluster; a run's particles are its clusters', in order)."""
    counts = [cluster.count for cluster in result.scenario.particles.clusters]
    owner = np.repeat(np.array(kinds, dtype=object), counts)
    end = np.asarray(result.particles_end, dtype=float)[: len(owner)]
    delivered = result.metrics.in_goal(end)
    row = {}
    for kind in PLACEMENTS:
        mine = owner == kind
        row |= {
            f"particles_{kind}": int(mine.sum()),
            f"delivered_{kind}": int(delivered[mine].sum()),
        }
    return row


def by_placement(rows: list[dict], name: str) -> dict:
    """Of a group of runs, the delivered share of each placement's particles, and (in
    brackets) that placement's share of all their particles."""
    total = max(sum(row.get("particles_total", 0) for row in rows), 1)
    line = {"family": name}
    for kind in PLACEMENTS:
        held = sum(row.get(f"particles_{kind}") or 0 for row in rows)
        got = sum(row.get(f"delivered_{kind}") or 0 for row in rows)
        line[kind] = f"{got / held:.2f} ({held / total:.0%})" if held else "-"
    return line


def losses(rows: list[dict], name: str) -> dict:
    """Of all the particles of a group of runs, the share in each class of loss."""
    total = max(sum(row["particles_total"] for row in rows), 1)
    shares = {fate: sum(int(row.get(fate) or 0) for row in rows) / total for fate in LOSSES}
    return {"family": name, **shares}


def with_measures(row: dict) -> dict:
    """The row with delivered_share, hard_cap and stuck_events (0 when not reported)."""
    total = row["particles_total"]
    hard_cap = not row["crashed"] and not row["reached_goal"]
    hard_cap = hard_cap and row["finish_time_s"] >= 2 * row["t_max"] - 1e-6
    share = row["particles_delivered"] / total if total else 0.0
    return {**row, "delivered_share": share, "hard_cap": hard_cap}


def figures(rows: list[dict], name: str) -> dict:
    """One line of the table for a group of runs."""
    shares = [row["delivered_share"] for row in rows]
    return {
        "family": name,
        "runs": len(rows),
        "reached_goal": float(np.mean([bool(row["reached_goal"]) for row in rows])),
        "delivered_median": float(np.median(shares)),
        "delivered_q1": float(np.percentile(shares, 25)),
        "hard_cap": sum(row["hard_cap"] for row in rows),
        "crashes": sum(row["crashed"] for row in rows),
        "stuck_events": sum(int(row.get("stuck_events") or 0) for row in rows),
    }


def severity(row: dict) -> tuple:
    """Sorts the worst run first: fewest delivered, then not at the goal, then latest."""
    return row["delivered_share"], row["reached_goal"], -row["finish_time_s"]


def worst_runs(runs: list[Run], rows: list[dict], families: list[str]) -> list[Run]:
    """Per family, the worst run (by severity) of those that did not crash."""
    worst = []
    for family in families:
        pairs = [(r, row) for r, row in zip(runs, rows, strict=True) if row["family"] == family]
        pairs = [(r, row) for r, row in pairs if not row["crashed"]]
        if pairs:
            worst.append(min(pairs, key=lambda pair: severity(pair[1]))[0])
    return worst


def run_picture(run: Run) -> RunPicture:
    """The run again, as the picture `socs run` draws."""
    return RunPicture.of_run(run_episode(run.scenario, run.seed))


def draw_worst(pictures: list[RunPicture], path: Path) -> None:
    """One panel per family: each worst run's picture, drawn to a PNG and tiled."""
    columns = min(3, len(pictures))
    rows = -(-len(pictures) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(7 * columns, 6.5 * rows), squeeze=False)
    with tempfile.TemporaryDirectory() as tmp:
        for ax, picture in zip(axes.flat, pictures, strict=False):
            png = Path(tmp) / f"{picture.scenario.name}.png"
            draw_run(picture, png)
            ax.imshow(plt.imread(png))
    for ax in axes.flat:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-family", type=int, default=8, help="workspaces per family")
    parser.add_argument("--jobs", type=int, default=1, help="parallel runs (default 1)")
    parser.add_argument("--families", default=",".join(FAMILIES), help="comma-separated")
    parser.add_argument("--first", type=int, default=0, help="first workspace seed (default 0)")
    parser.add_argument(
        "--episode-seed",
        type=seed_list,
        default=[0],
        help="the runs' seeds: 0, 0,1 or 0-1 (default 0); each workspace runs at each",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/generalization"), help="dir")
    args = parser.parse_args(argv)
    families = [name.strip() for name in args.families.split(",") if name.strip()]
    unknown = [name for name in families if name not in FAMILIES]
    if unknown:
        parser.error(f"--families: unknown {', '.join(unknown)} (known: {', '.join(FAMILIES)})")
    if args.per_family < 1 or args.jobs < 1:
        parser.error("--per-family and --jobs must be at least 1")
    if args.first < 0:
        parser.error("--first must be at least 0")
    start = time.perf_counter()
    runs = workspace_runs(families, args.per_family, args.episode_seed, args.first)
    progress = sys.stderr.isatty()
    rows = [
        with_measures(row) for row in execute(runs, args.jobs, progress=progress, work=guarded_row)
    ]
    table = [figures([r for r in rows if r["family"] == f], f) for f in families]
    table.append(figures(rows, "overall"))
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "generalization.csv", rows, COLUMNS)
    pictures = execute(worst_runs(runs, rows, families), args.jobs, work=run_picture)
    draw_worst(pictures, args.out / "worst.png")
    wall = time.perf_counter() - start
    print(markdown_table(table, TABLE), end="")
    lost = [losses([r for r in rows if r["family"] == f], f) for f in families]
    lost.append(losses(rows, "overall"))
    print("\nShare of all particles not delivered, by where they ended:")
    print(markdown_table(lost, ["family", *LOSSES]), end="")
    placed = [by_placement([r for r in rows if r["family"] == f], f) for f in families]
    placed.append(by_placement(rows, "overall"))
    print("\nDelivered share by where the clusters were put (their share of all particles):")
    print(markdown_table(placed, ["family", *PLACEMENTS]), end="")
    print(
        f"{len(runs)} runs in {wall:.0f} s; written {args.out / 'generalization.csv'}, "
        f"{args.out / 'worst.png'}"
    )
    result = {"families": {row["family"]: row for row in table[:-1]}, "overall": table[-1]}
    result["losses"] = {row["family"]: row for row in lost}
    result["placements"] = {row["family"]: row for row in placed}
    result |= {"wall_s": round(wall, 1), "per_family": args.per_family}
    result |= {"first": args.first, "jobs": args.jobs, "episode_seeds": args.episode_seed}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
