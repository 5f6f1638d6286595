"""What the episode's motion costs the physics: the frozen scene against the replayed
motion, each with the rangefinders on (as the episode steps them, once a control tick)
and off.

benchmarks/episode.py's overhead ratio divides by the frozen, controller-free scene, so
whatever makes the moving scene's physics dearer counts as overhead there. This splits
that extra cost: with the rangefinders off, the two legs differ only by the motion's
contacts (it also prints how many contacts there were at the end of the ticks).

    MUJOCO_GL=disable python benchmarks/motion_physics.py [--scenario paper_fig8] [--repeat 3]

Prints one line per leg (fastest of --repeat) and, last, one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

from episode import initial_physics, recorded_inputs  # noqa: E402  (beside this file)

from socs_mj.config import ScenarioError, load_scenario  # noqa: E402
from socs_mj.sim.physics import SENSORS_OFF  # noqa: E402


def time_leg(scenario, seed: int, inputs: list, moving: bool, rays: bool) -> tuple:
    """Wall seconds of stepping a fresh physics through the episode's ticks, with its
    recorded commands and forces (`moving`) or frozen, the contacts summed over the
    ends of the ticks, and the physics as it ends."""
    physics = initial_physics(scenario, seed)
    data = physics.data.ptr
    if not rays:
        physics.model.ptr.opt.disableflags |= SENSORS_OFF
    contacts = 0
    start = time.perf_counter()
    for nstep, ctrl, force in inputs:
        if moving:
            data.ctrl[:] = ctrl
            data.qfrc_applied[:] = force
        physics.step(nstep)
        contacts += data.ncon
    return time.perf_counter() - start, contacts, physics


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig8", help="bundled name or TOML path")
    parser.add_argument("--seed", type=int, help="episode seed (default: the scenario's)")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions; the fastest counts")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as err:
        parser.exit(2, f"{err}\n")
    seed = scenario.seed if args.seed is None else args.seed
    inputs, _ = recorded_inputs(scenario, seed)
    legs = {(moving, rays): [] for moving in (False, True) for rays in (False, True)}
    for _ in range(args.repeat):
        for moving, rays in legs:
            legs[moving, rays].append(time_leg(scenario, seed, inputs, moving, rays))
    result = {}
    for (moving, rays), runs in legs.items():
        wall, contacts, _ = min(runs, key=lambda run: run[0])
        name = f"{'replayed' if moving else 'frozen'}_{'rays' if rays else 'no_rays'}"
        print(f"{name:18s} {wall:.3f} s wall, {contacts} contacts at the ends of the ticks")
        result[f"{name}_wall_s"], result[f"{name}_contacts"] = wall, contacts
    for rays in ("rays", "no_rays"):
        result[f"motion_ratio_{rays}"] = (
            result[f"replayed_{rays}_wall_s"] / result[f"frozen_{rays}_wall_s"]
        )
    result.update(scenario=scenario.name, seed=seed)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
