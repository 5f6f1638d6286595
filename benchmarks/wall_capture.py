"""Wall capture: one cluster against a wall, in an open arena, and nothing else.

The `walls` and `concave` families lose most of their particles at walls (over half of
them: `benchmarks/generalization.py`'s second table), but each of their runs mixes
exploration, several clusters and the clock, and one run's delivered share swings by
up to 0.3 with any change to the flock's motion. Here the flock meets a single
cluster of CLUSTER particles against the north wall of a 12 x 10 m arena, so what a
run delivers says how well the flock takes a cluster off a wall. At 16 seeds (48
runs, about 30 s on 2 cores) the sweep's facing fix moved the overall mean delivered
share by 0.002 (0.288 to 0.290) and the sweep of branch `gen-sweep` by 0.09 (to
0.379): CHANGELOG.md.

Placements (the cluster's centre): `wall`, 0.3 m off the north wall in the middle;
`off`, 0.8 m off it; `corner`, 0.3 m off both walls of the north-east corner. With
`--pockets`, three more: the cluster inside a U pocket open to the south, 2.5 m deep
with 0.4 m walls, 2.0 m (`pocket20`), 2.6 m (`pocket26`) or 3.2 m (`pocket32`) wide
inside, as `concave` and `large` workspaces put theirs; the flock at its narrowest
passes 2.1 m. Each runs at episode seeds 0..K-1 (default 16), every controller key at
its default.
Prints, per placement and overall: runs, the median and mean delivered share, the
mean share the cage ever collected, and runs with a `wall_sweep` event; the last line
is one JSON object of the same figures.

    MUJOCO_GL=disable python benchmarks/wall_capture.py [--seeds 16] [--jobs 2] [--pockets]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics

os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.analysis.sweep import Run, episode_result, execute, markdown_table  # noqa: E402
from socs_mj.config import parse_scenario  # noqa: E402

CLUSTER = 20  # particles: the auto flock has 7 robots, as in the `walls` workspaces
PLACEMENTS = {"wall": (6.0, 9.7), "off": (6.0, 9.2), "corner": (11.7, 9.7)}
POCKETS = {"pocket20": 2.0, "pocket26": 2.6, "pocket32": 3.2}  # inner widths, m
POCKET_TOP, POCKET_DEPTH, POCKET_WALL = 9.5, 2.5, 0.4  # m: y of its back, depth, walls
SPREAD, POCKET_SPREAD = 0.7, 0.5  # m: the cluster's, against a wall and in a pocket
TEMPLATE = """
name = "wall_capture_{placement}"
[arena]
size = [12.0, 10.0]
[robots]
count = 10
[depot]
center = [6.0, 1.0]
size = [2.6, 1.6]
[goal]
center = [1.8, 4.0]
radius = 1.4
[supervisor]
t_max = 240.0
[[particles.clusters]]
center = [{x}, {y}]
count = {count}
spread = {spread}
"""


def placement_runs(seeds: int, pockets: bool = False) -> list[Run]:
    """Every placement (and with `pockets` every pocket) at episode seeds 0..seeds-1."""
    texts = {
        placement: TEMPLATE.format(placement=placement, x=x, y=y, count=CLUSTER, spread=SPREAD)
        for placement, (x, y) in PLACEMENTS.items()
    }
    if pockets:
        texts |= {name: pocket_text(name, width) for name, width in POCKETS.items()}
    runs = []
    for placement, text in texts.items():
        scenario = parse_scenario(text, f"wall_capture_{placement}.toml")
        runs += [Run(scenario, seed, values=(("placement", placement),)) for seed in range(seeds)]
    return runs


def pocket_text(name: str, inner: float) -> str:
    """The arena with a U pocket `inner` m wide inside, open to the south, in the middle
    below the north wall, and the cluster 0.9 m in front of the pocket's back."""
    wall, width = POCKET_WALL, inner + 2 * POCKET_WALL
    left, top, bottom = 6.0 - width / 2, POCKET_TOP, POCKET_TOP - POCKET_DEPTH
    right = left + width
    outline = [(left, bottom), (left, top), (right, top), (right, bottom)]
    outline += [(right - wall, bottom), (right - wall, top - wall)]
    outline += [(left + wall, top - wall), (left + wall, bottom)]
    polygon = ", ".join(f"[{x:.2f}, {y:.2f}]" for x, y in outline)
    cluster = {"x": 6.0, "y": top - wall - 0.9, "count": CLUSTER, "spread": POCKET_SPREAD}
    text = TEMPLATE.format(placement=name, **cluster)
    return text + f"[[obstacles]]\npolygon = [{polygon}]\n"


def capture_row(run: Run) -> dict:
    """What one run delivered and caged, and whether it swept the wall."""
    result = episode_result(run)
    summary = result.summary
    total = summary["particles_total"]
    return {
        **dict(run.values),
        "seed": run.seed,
        "delivered_share": summary["particles_delivered"] / total,
        "collected_share": summary["particles_collected"] / total,
        "swept": any(event.kind == "wall_sweep" for event in result.metrics.events),
    }


def figures(rows: list[dict], name: str) -> dict:
    """A group of runs' figures."""
    delivered = [row["delivered_share"] for row in rows]
    return {
        "placement": name,
        "runs": len(rows),
        "delivered_median": round(statistics.median(delivered), 3),
        "delivered_mean": round(statistics.fmean(delivered), 3),
        "collected_mean": round(statistics.fmean(row["collected_share"] for row in rows), 3),
        "swept": sum(row["swept"] for row in rows),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=16, help="episode seeds per placement")
    parser.add_argument("--jobs", type=int, default=1, help="parallel runs (default 1)")
    parser.add_argument("--pockets", action="store_true", help="the U pockets as well")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be at least 1")
    runs = placement_runs(args.seeds, args.pockets)
    rows = execute(runs, jobs=args.jobs, work=capture_row)
    names = list(dict.fromkeys(dict(run.values)["placement"] for run in runs))
    table = [figures([r for r in rows if r["placement"] == p], p) for p in names]
    table.append(figures(rows, "overall"))
    print(markdown_table(table, list(table[0])))
    print(json.dumps(table))


if __name__ == "__main__":
    main()
