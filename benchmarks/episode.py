"""Time one full episode against the controller-free physics of the same scene.

1. The full closed-loop episode: `socs_mj.env.task.environment` stepped from reset to its
   last step (controller, particle behaviour, metrics, rangefinders at the control rate).
2. Controller-free: the same scenario compiled into a fresh `SocsPhysics`, put in the
   same initial state by the task's `initialize_episode`, then stepped for the same
   simulated time exactly as the episode steps it (`SocsPhysics.step`, rangefinders
   once per control period), with zero ctrl and no particle forces.
3. Replayed: the same fresh physics stepped the same way with the episode's own robot
   commands and particle forces, tick by tick, recorded in a separate untimed episode.
   It moves exactly as the episode did (checked: it ends in the episode's state), so it
   does the physics work of the motion (contacts, the solver) with no controller. The
   frozen controller-free scene of 2. does none of that work.
4. For reference, raw `mujoco.mj_step` on that model, which computes the rangefinders on
   every step as MuJoCo does by default.

Each measurement is repeated (--repeat, interleaved) and the fastest kept. Prints one
readable line per measurement and, last, one JSON object: realtime_factor (simulated s /
wall s of the full episode), overhead_ratio (full episode wall / controller-free wall),
replay_overhead_ratio (full episode wall / replayed wall: what the controller, particles
and task add to the physics of the same motion), raw_mj_step_ratio (full episode wall /
raw mj_step wall), controller_ms_per_tick (the
episode's wall time outside SocsPhysics.step per control tick: the controller, the
particles, the metrics and dm_control's step), the wall times, sim_time_s, scenario, seed.

    MUJOCO_GL=disable python benchmarks/episode.py [--scenario paper_fig8] [--seed 0]

`--scenario fishnet_3d` times the 3D fishing-net variant the same way; `--scaled N M`
the Figure 8 workspace scaled to N robots and M particles (benchmarks/scenes.py);
`--set KEY=VALUE` overrides a scenario key, e.g. `--set sim.timestep=0.02` to time
a coarser physics step.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from scenes import scaled_scenario  # noqa: E402  (beside this file)

from socs_mj.cli.parser import add_overrides  # noqa: E402
from socs_mj.config import ScenarioError, load_scenario, parse_override  # noqa: E402
from socs_mj.env.task import SocsTask, environment  # noqa: E402
from socs_mj.sim.physics import SocsPhysics  # noqa: E402


class _RecordedStep:
    """Wraps one physics' step to keep the robot commands and particle forces each
    step was given, for a replay of the same motion without the controller."""

    def __init__(self, physics):
        self.physics, self.step, self.inputs = physics, physics.step, []

    def __call__(self, nstep: int = 1) -> None:
        data = self.physics.data.ptr
        self.inputs.append((nstep, data.ctrl.copy(), data.qfrc_applied.copy()))
        self.step(nstep)


class _TimedStep:
    """Wraps one physics' step to add up its wall time and count its calls: the rest of
    an episode's wall time is what the controller, the particles and the task cost."""

    def __init__(self, physics):
        self.step, self.wall, self.calls = physics.step, 0.0, 0

    def __call__(self, nstep: int = 1) -> None:
        start = time.perf_counter()
        self.step(nstep)
        self.wall += time.perf_counter() - start
        self.calls += 1


def _run_to_end(env) -> None:
    step = env.reset()
    while not step.last():
        step = env.step()


def time_episode(scenario, seed: int) -> tuple[float, float, float, dict]:
    """Wall seconds, simulated seconds, the wall seconds outside the physics per
    control tick, and the summary of one full episode (reset included)."""
    env = environment(scenario, seed)
    timed = env.physics.step = _TimedStep(env.physics)
    start = time.perf_counter()
    _run_to_end(env)
    wall = time.perf_counter() - start
    per_tick = (wall - timed.wall) / max(timed.calls, 1)
    return wall, float(env.physics.time()), per_tick, env.task.summary(env.physics)


def initial_physics(scenario, seed: int) -> SocsPhysics:
    """A fresh physics of the scenario in the state its episode starts from, with no
    command and no particle force: what the legs without the controller step."""
    physics = SocsPhysics.from_scenario(scenario)
    task = SocsTask(scenario, seed)
    with physics.reset_context():
        task.initialize_episode(physics)
    physics.data.ctrl[:] = 0.0
    physics.data.qfrc_applied[:] = 0.0
    return physics


def time_controller_free(scenario, seed: int, sim_time: float) -> float:
    """Wall seconds of stepping the episode's physics, as the episode does, with no controller."""
    physics = initial_physics(scenario, seed)
    per_tick = scenario.sim.steps_per_control
    ticks = round(sim_time / (per_tick * scenario.sim.timestep))
    start = time.perf_counter()
    for _ in range(ticks):
        physics.step(per_tick)
    return time.perf_counter() - start


def recorded_inputs(scenario, seed: int) -> tuple[list, np.ndarray]:
    """Each step's (substeps, ctrl, qfrc_applied) of one untimed episode, and its final qpos."""
    env = environment(scenario, seed)
    recorded = env.physics.step = _RecordedStep(env.physics)
    _run_to_end(env)
    return recorded.inputs, env.physics.data.qpos.copy()


def time_replay(scenario, seed: int, inputs: list, final_qpos: np.ndarray) -> float:
    """Wall seconds of stepping a fresh physics with the recorded inputs; raises if it
    does not end where the episode did (then it would not be the same motion)."""
    physics = initial_physics(scenario, seed)
    data = physics.data.ptr
    start = time.perf_counter()
    for nstep, ctrl, force in inputs:
        data.ctrl[:] = ctrl
        data.qfrc_applied[:] = force
        physics.step(nstep)
    wall = time.perf_counter() - start
    if not np.array_equal(physics.data.qpos, final_qpos):
        raise RuntimeError("the replay did not reproduce the episode's motion")
    return wall


def time_raw_mj_step(scenario, seed: int, sim_time: float) -> float:
    """Wall seconds of raw mj_step (rangefinders on every step) for the same time."""
    physics = initial_physics(scenario, seed)
    model, data = physics.model.ptr, physics.data.ptr
    start = time.perf_counter()
    mujoco.mj_step(model, data, round(sim_time / model.opt.timestep))
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig8", help="bundled name or TOML path")
    parser.add_argument("--seed", type=int, help="episode seed (default: the scenario's)")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions; the fastest counts")
    parser.add_argument(
        "--scaled", type=int, nargs=2, metavar=("N", "M"), help="scaled paper_fig8 instead"
    )
    add_overrides(parser, "override a scenario key, e.g. --set sim.timestep=0.02 (repeatable)")
    args = parser.parse_args(argv)
    try:
        overrides = dict(parse_override(text) for text in args.overrides) or None
        if args.scaled:
            scenario = scaled_scenario(*args.scaled, overrides)
        else:
            scenario = load_scenario(args.scenario, overrides)
    except ScenarioError as err:
        parser.exit(2, f"{err}\n")  # one line, as the CLI's bad input
    seed = scenario.seed if args.seed is None else args.seed

    inputs, final_qpos = recorded_inputs(scenario, seed)
    runs = []
    for _ in range(args.repeat):
        episode_wall, sim_time, per_tick, summary = time_episode(scenario, seed)
        free_wall = time_controller_free(scenario, seed, sim_time)
        replay_wall = time_replay(scenario, seed, inputs, final_qpos)
        raw_wall = time_raw_mj_step(scenario, seed, sim_time)
        runs.append((episode_wall, free_wall, replay_wall, raw_wall, per_tick))
    columns = zip(*runs, strict=True)
    episode_wall, free_wall, replay_wall, raw_wall, per_tick = (min(c) for c in columns)
    print(
        f"episode          {scenario.name} seed {seed}: {sim_time:.1f} s simulated in "
        f"{episode_wall:.2f} s wall ({sim_time / episode_wall:.0f}x real time); "
        f"reached_goal {summary['reached_goal']}, net_score {summary['net_score']}; "
        f"{per_tick * 1e3:.3f} ms a control tick outside the physics"
    )
    print(
        f"controller-free  same physics, same stepping: {free_wall:.2f} s wall "
        f"({sim_time / free_wall:.0f}x real time)"
    )
    print(
        f"replayed         the episode's motion, no controller: {replay_wall:.2f} s wall "
        f"({sim_time / replay_wall:.0f}x real time)"
    )
    print(
        f"raw mj_step      rangefinders every step: {raw_wall:.2f} s wall "
        f"({sim_time / raw_wall:.0f}x real time)"
    )
    result = {
        "realtime_factor": sim_time / episode_wall,
        "overhead_ratio": episode_wall / free_wall,
        "replay_overhead_ratio": episode_wall / replay_wall,
        "raw_mj_step_ratio": episode_wall / raw_wall,
        "controller_ms_per_tick": per_tick * 1e3,
        "episode_wall_s": episode_wall,
        "controller_free_wall_s": free_wall,
        "replay_wall_s": replay_wall,
        "raw_mj_step_wall_s": raw_wall,
        "sim_time_s": sim_time,
        "scenario": scenario.name,
        "seed": seed,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
