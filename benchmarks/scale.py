"""How the cost of a tick grows with the robots N and the particles M.

For each N in --robots and M in --particles (default 11, 20, 40 and 64, 500, 2000) it
builds the scaled Figure 8 scene (benchmarks/scenes.py: the arena grows with M) and, in
a fresh process of its own, times --sim-time simulated seconds (default 30, from the
reset) of

1. the full closed-loop episode (controller, particle behaviour, metrics), and
2. the controller-free physics of the same scene for the same time
   (benchmarks/episode.py's second leg),

each the fastest of --repeat. It prints one row per scene: the real-time factor, the
overhead (1 / 2), the controller's own cost (1 - 2) per simulated second, the peak
memory of the process (resident set), and the build time. Then it fits

    controller cost ~ N^a M^b

by least squares on the logarithms, and prints a and b. Its last line is one JSON
object: the rows, exponent_robots (a), exponent_particles (b).

    MUJOCO_GL=disable python benchmarks/scale.py [--robots 11 20 40] [--particles 64 500 2000]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
from episode import time_controller_free  # noqa: E402  (beside this file)
from scenes import scaled_scenario  # noqa: E402

from socs_mj.env.task import environment  # noqa: E402


def time_steps(env, sim_time: float) -> float:
    """Wall seconds of stepping a fresh episode (reset included) for `sim_time`."""
    start = time.perf_counter()
    step = env.reset()
    while not step.last() and env.physics.time() < sim_time - 1e-9:
        step = env.step()
    return time.perf_counter() - start


def measure(robots: int, particles: int, sim_time: float, repeat: int) -> dict:
    """One scene's row (run in a process of its own, so that its peak memory is its own)."""
    scenario = scaled_scenario(robots, particles)
    start = time.perf_counter()
    env = environment(scenario, scenario.seed)
    build = time.perf_counter() - start
    runs = [(time_steps(env, sim_time), time_controller_free(scenario, scenario.seed, sim_time))]
    runs += [
        (time_steps(env, sim_time), time_controller_free(scenario, scenario.seed, sim_time))
        for _ in range(repeat - 1)
    ]
    episode, free = (min(column) for column in zip(*runs, strict=True))
    return {
        "robots": robots,
        "particles": particles,
        "arena_m": scenario.arena.size[0],
        "sim_time_s": sim_time,
        "realtime_factor": sim_time / episode,
        "overhead_ratio": episode / free,
        "controller_ms_per_sim_s": 1000.0 * max(episode - free, 1e-9) / sim_time,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "build_s": build,
    }


def fit_exponents(rows: list[dict]) -> tuple[float, float]:
    """a, b of controller cost ~ N^a M^b, least squares on the logarithms."""
    design = np.array([[1.0, np.log(r["robots"]), np.log(r["particles"])] for r in rows])
    cost = np.log([r["controller_ms_per_sim_s"] for r in rows])
    (_, a, b), *_ = np.linalg.lstsq(design, cost, rcond=None)
    return float(a), float(b)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[11, 20, 40])
    parser.add_argument("--particles", type=int, nargs="+", default=[64, 500, 2000])
    parser.add_argument("--sim-time", type=float, default=30.0, help="simulated s per scene")
    parser.add_argument("--repeat", type=int, default=1, help="repetitions; the fastest counts")
    args = parser.parse_args(argv)
    context = multiprocessing.get_context("spawn")
    print(
        f"{'N':>3} {'M':>5} {'arena':>6} {'x real':>7} {'overhead':>8} "
        f"{'ctrl ms/s':>9} {'peak MiB':>8} {'build s':>7}"
    )
    rows = []
    for robots in args.robots:
        for particles in args.particles:
            with context.Pool(1) as pool:  # a fresh process: its peak memory is this scene's
                row = pool.apply(measure, (robots, particles, args.sim_time, args.repeat))
            rows.append(row)
            print(
                f"{robots:3d} {particles:5d} {row['arena_m']:5.0f}m "
                f"{row['realtime_factor']:7.1f} {row['overhead_ratio']:8.2f} "
                f"{row['controller_ms_per_sim_s']:9.1f} {row['peak_rss_mib']:8.0f} "
                f"{row['build_s']:7.1f}",
                flush=True,
            )
    a, b = fit_exponents(rows) if len(rows) >= 3 else (float("nan"), float("nan"))
    print(f"controller cost ~ N^{a:.2f} M^{b:.2f}")
    result = {"rows": rows, "exponent_robots": a, "exponent_particles": b}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
