"""Where a run's time goes: seconds, metres and speed of the flock's centre per activity.

Exploring is split by what the first formation heads for (a random goal, a cluster,
a wall sweep, none) and whether the flock carries particles; then forming, split
formations and exploiting. A change that speeds up one activity can only help as much
as the time spent in it: on generated `large` workspaces most of a run is spent
exploring with a load, not travelling empty (`large-3`: about 400 of 700 s).

    MUJOCO_GL=disable python benchmarks/time_budget.py [--families large,walls]
        [--per-family 2] [--first 0] [--episode-seed 0] [SCENARIO ...]

SCENARIO is a bundled name or a TOML file; without one, generated workspaces are run
(socs_mj.analysis.workspaces). The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import collections
import json
import os

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from socs_mj.analysis.sweep import markdown_table  # noqa: E402
from socs_mj.analysis.workspaces import generate  # noqa: E402
from socs_mj.config import load_scenario, parse_scenario  # noqa: E402
from socs_mj.env.task import environment  # noqa: E402


def activity(state) -> str:
    """What the flock is doing this control tick."""
    if not state.formed:
        return "forming"
    if not state.exploring:
        return "exploiting"
    if len(state.formations) > 1:
        return "split"
    goal = state.first.temporary_goal
    doing = "no goal" if goal is None else goal.kind if goal.sweep is None else "wall sweep"
    return doing + (", loaded" if state.collected else "")


def budget(scenario, seed: int) -> dict[str, dict[str, float]]:
    """Seconds, metres and mean speed of the first formation's centre per activity."""
    env = environment(scenario, seed)
    seconds, metres = collections.Counter(), collections.Counter()
    period = 1.0 / scenario.sim.control_hz
    step, last = env.reset(), None
    while not step.last():
        step = env.step()
        state = env.task.record
        doing, centre = activity(state), state.first.centre.copy()
        seconds[doing] += period
        if last is not None:
            metres[doing] += float(np.linalg.norm(centre - last))
        last = centre
    figures = {}
    for doing, s in seconds.most_common():
        figures[doing] = {"s": round(s, 1), "m": round(metres[doing], 1)}
        figures[doing]["m_per_s"] = round(metres[doing] / s, 3)
    return figures


def scenarios(args) -> list[tuple[str, object]]:
    if args.scenario:
        return [(name, load_scenario(name)) for name in args.scenario]
    runs = []
    for family in args.families.split(","):
        for seed in range(args.first, args.first + args.per_family):
            name = f"{family}-{seed}"
            runs.append((name, parse_scenario(generate(family, seed), f"{name}.toml")))
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="*", help="bundled names or TOML files")
    parser.add_argument("--families", default="large,walls")
    parser.add_argument("--per-family", type=int, default=2)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--episode-seed", type=int, default=0)
    args = parser.parse_args()
    report = {}
    for name, scenario in scenarios(args):
        report[name] = budget(scenario, args.episode_seed)
        rows = [{"activity": doing, **figures} for doing, figures in report[name].items()]
        print(f"\n{name}\n" + markdown_table(rows, ["activity", "s", "m", "m_per_s"]), flush=True)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
