"""Time a random-action `velocity` mode episode: what a learner pays per episode.

A policy draws every robot's velocity uniformly from the action spec each control
period (seeded), and the episode runs from reset to its end (random robots rarely
bring the flock's centre into the goal, so it is the time limit, 2·T_max) with the
local observation built every step. The policy's own time is included. Prints one
readable line and, last, one JSON object: realtime_factor (simulated s / wall s),
steps_per_s, wall_s, sim_time_s, steps, scenario, seed; the fastest of --repeat runs.

    MUJOCO_GL=disable python benchmarks/velocity.py [--scenario paper_fig8] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from socs_mj.env.suite import load  # noqa: E402

TARGET = 50.0  # times real time, the bar for a random-action episode


def random_episode(env, seed: int) -> tuple[float, float, int]:
    """Wall seconds, simulated seconds and steps of one episode under random actions."""
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    step, steps = env.reset(), 0
    while not step.last():
        step = env.step(rng.uniform(spec.minimum, spec.maximum, spec.shape))
        steps += 1
    return time.perf_counter() - start, float(env.physics.time()), steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig8")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    env = load(args.scenario, seed=args.seed, control="velocity")
    wall, sim, steps = min(random_episode(env, args.seed) for _ in range(args.repeat))
    factor = sim / wall
    verdict = "meets" if factor >= TARGET else "misses"
    print(
        f"random velocity episode on {args.scenario}: {sim:.0f} sim s, {steps} steps in "
        f"{wall:.2f} s wall = {factor:.0f}x real time ({verdict} the {TARGET:.0f}x target)"
    )
    result = {
        "realtime_factor": round(factor, 2),
        "steps_per_s": round(steps / wall, 1),
        "wall_s": round(wall, 3),
        "sim_time_s": sim,
        "steps": steps,
        "scenario": args.scenario,
        "seed": args.seed,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
