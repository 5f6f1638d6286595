"""Time one full episode against the bare physics of the same scene.

1. The full closed-loop episode: `socs_mj.task.environment` stepped from reset to its
   last step (controller, particle behaviour, metrics, rangefinders at the control rate).
2. The same scenario compiled into a fresh `SocsPhysics`, put in the same initial state
   by the task's `initialize_episode`, then stepped with `mujoco.mj_step` on the raw
   model and data for the same simulated time, with zero ctrl and no particle forces
   (MuJoCo computes the rangefinders on every step, as it does by default). For
   reference it is also timed with the rangefinders only at the control rate, as the
   episode runs them; that line is informational and not part of the JSON.

Prints one readable line per measurement and, last, one JSON object:
realtime_factor (simulated s / wall s of the full episode), overhead_ratio (full
episode wall / controller-free wall), episode_wall_s, physics_wall_s, sim_time_s,
scenario, seed.

    MUJOCO_GL=disable python benchmarks/episode.py [--scenario paper_fig8] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco  # noqa: E402

from socs_mj.physics import SocsPhysics  # noqa: E402
from socs_mj.scenario import load_scenario  # noqa: E402
from socs_mj.task import SocsTask, environment  # noqa: E402


def time_episode(scenario, seed: int) -> tuple[float, float, dict]:
    """Wall seconds, simulated seconds and summary of one full episode (reset included)."""
    env = environment(scenario, seed)
    start = time.perf_counter()
    step = env.reset()
    while not step.last():
        step = env.step()
    wall = time.perf_counter() - start
    return wall, float(env.physics.time()), env.task.summary(env.physics)


def time_bare_physics(
    scenario, seed: int, sim_time: float, sensor_every: int = 1
) -> tuple[float, int]:
    """Wall seconds and step count of raw mj_step from the episode's initial state.

    With `sensor_every` > 1 the rangefinders run only on every sensor_every-th step,
    as the episode runs them (at the control rate).
    """
    physics = SocsPhysics.from_scenario(scenario)
    task = SocsTask(scenario, seed)
    with physics.reset_context():
        task.initialize_episode(physics)
    physics.data.ctrl[:] = 0.0
    physics.data.qfrc_applied[:] = 0.0
    model, data = physics.model.ptr, physics.data.ptr
    nstep = round(sim_time / model.opt.timestep)
    if sensor_every == 1:
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep)
        return time.perf_counter() - start, nstep
    flags = model.opt.disableflags
    start = time.perf_counter()
    for _ in range(nstep // sensor_every):
        model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_SENSOR
        mujoco.mj_step(model, data, sensor_every - 1)
        model.opt.disableflags = flags
        mujoco.mj_step(model, data)
    return time.perf_counter() - start, nstep // sensor_every * sensor_every


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig8", help="bundled name or TOML path")
    parser.add_argument("--seed", type=int, help="episode seed (default: the scenario's)")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    seed = scenario.seed if args.seed is None else args.seed

    episode_wall, sim_time, summary = time_episode(scenario, seed)
    print(
        f"episode  {scenario.name} seed {seed}: {sim_time:.1f} s simulated in "
        f"{episode_wall:.2f} s wall ({sim_time / episode_wall:.0f}x real time); "
        f"reached_goal {summary['reached_goal']}, net_score {summary['net_score']}"
    )
    physics_wall, nstep = time_bare_physics(scenario, seed, sim_time)
    print(
        f"physics  same model, no controller: {nstep} mj_step in {physics_wall:.2f} s wall "
        f"({sim_time / physics_wall:.0f}x real time, "
        f"{1e6 * physics_wall / nstep:.1f} us per step)"
    )
    every = scenario.sim.steps_per_control
    control_rate_wall, _ = time_bare_physics(scenario, seed, sim_time, sensor_every=every)
    print(
        f"physics  same, rangefinders only every {every} steps (as in the episode): "
        f"{control_rate_wall:.2f} s wall ({sim_time / control_rate_wall:.0f}x real time); "
        f"full episode / this: {episode_wall / control_rate_wall:.2f}x"
    )
    ratio = episode_wall / physics_wall
    print(f"overhead full episode / bare physics: {ratio:.2f}x")
    result = {
        "realtime_factor": sim_time / episode_wall,
        "overhead_ratio": ratio,
        "episode_wall_s": episode_wall,
        "physics_wall_s": physics_wall,
        "sim_time_s": sim_time,
        "scenario": scenario.name,
        "seed": seed,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
