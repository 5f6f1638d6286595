"""How a sweep scales with --jobs: the same runs with jobs 1 and jobs 2 (or --jobs N).

1. The sweep's runs (seeds 0..runs-1 of a scenario, online model) with `jobs=1`,
   in this process, as `socs sweep --jobs 1` runs them.
2. The same runs with `jobs=N` on joblib's process pool, as `socs sweep --jobs N`
   does (loky keeps its workers between repetitions: start-up counts only in the first).
3. For reference, raw `mujoco.mj_step` on the same scene for all the runs' simulated
   time, one process.

The rows of 1 and 2 must be identical (it stops with an error if not). Prints one
readable line per measurement and, last, one JSON object: speedup (jobs-1 wall /
jobs-N wall), efficiency (speedup / N), raw_mj_step_ratio_jobs1 and
raw_mj_step_ratio_jobsN (sweep wall / raw mj_step wall of the same simulated time),
the wall times (fastest of --repeat, interleaved), runs, sim_time_s, scenario, and
the machine's 1-minute load average before and after (other work on the cores skews
the speedup: measure on an idle machine).

    MUJOCO_GL=disable python benchmarks/sweep_scaling.py [--scenario paper_fig8] [--runs 8]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

from episode import time_raw_mj_step  # noqa: E402  (benchmarks/episode.py, beside this file)

from socs_mj.analysis.sweep import Run, execute  # noqa: E402
from socs_mj.config import load_scenario


def time_sweep(runs: list[Run], jobs: int) -> tuple[float, list[dict]]:
    start = time.perf_counter()
    rows = execute(runs, jobs=jobs)
    return time.perf_counter() - start, rows


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig8", help="bundled name or TOML path")
    parser.add_argument("--runs", type=int, default=8, help="seeds 0..runs-1 (default 8)")
    parser.add_argument("--jobs", type=int, default=2, help="jobs to compare with 1 (default 2)")
    parser.add_argument("--repeat", type=int, default=2, help="repetitions; the fastest counts")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    runs = [Run(scenario, seed) for seed in range(args.runs)]
    load_before = os.getloadavg()[0]

    serial, parallel = [], []
    for _ in range(args.repeat):  # interleaved, so a busy spell hits both alike
        serial.append(time_sweep(runs, 1))
        parallel.append(time_sweep(runs, args.jobs))
    serial_wall, serial_rows = min(serial, key=lambda timed: timed[0])
    parallel_wall, parallel_rows = min(parallel, key=lambda timed: timed[0])
    if any(rows != serial_rows for _, rows in serial + parallel):
        raise SystemExit("rows differ between jobs 1 and jobs N: results depend on the jobs")
    sim_time = sum(row["finish_time_s"] for row in serial_rows)
    raw_wall = time_raw_mj_step(scenario, scenario.seed, sim_time)
    speedup = serial_wall / parallel_wall
    print(f"jobs 1        {args.runs} runs of {scenario.name}: {serial_wall:.2f} s wall")
    print(
        f"jobs {args.jobs}        same runs, identical rows: {parallel_wall:.2f} s wall "
        f"(speedup {speedup:.2f}x, efficiency {speedup / args.jobs:.0%})"
    )
    print(f"raw mj_step   {sim_time:.0f} s simulated, one process: {raw_wall:.2f} s wall")
    result = {
        "speedup": speedup,
        "efficiency": speedup / args.jobs,
        "raw_mj_step_ratio_jobs1": serial_wall / raw_wall,
        "raw_mj_step_ratio_jobsN": parallel_wall / raw_wall,
        "jobs1_wall_s": serial_wall,
        "jobsN_wall_s": parallel_wall,
        "raw_mj_step_wall_s": raw_wall,
        "jobs": args.jobs,
        "runs": args.runs,
        "sim_time_s": sim_time,
        "scenario": scenario.name,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg()[0],
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
