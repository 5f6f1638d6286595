"""Cost of the MCAP log: the same episode with and without it, side by side.

Runs `socs_mj.env.rollout.run_episode` on a scenario (default paper_fig8) alternately with
the LogWriter observer (what `socs run` does) and without it (`socs run --no-log`),
--repeat times each, and keeps the fastest of each. Also reports the log's size and,
with --video, the time to render it to MP4 (socs replay --video). Prints readable
lines and, last, one JSON object: overhead (log wall / no-log wall - 1), the walls,
log_bytes, ticks, sim_time_s and, with --video, video_wall_s and video_frames_per_s.

    MUJOCO_GL=disable python benchmarks/log_overhead.py [--scenario NAME] [--repeat 3] [--video]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

# Run as a script, this file's folder comes first on sys.path and the file itself would
# shadow the standard library's `logging` for everything imported below.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.config import load_scenario  # noqa: E402
from socs_mj.env.rollout import run_episode  # noqa: E402
from socs_mj.io.log import LogWriter, read_log  # noqa: E402

OVERHEAD_TARGET = 0.15
SIZE_TARGET_BYTES = 10 * 1024 * 1024


def time_run(scenario, seed: int, log_path: Path | None) -> tuple[float, dict]:
    """Wall seconds of one episode (environment build included), and its summary."""
    start = time.perf_counter()
    observer = None if log_path is None else LogWriter(log_path, scenario, seed)
    result = run_episode(scenario, seed, observer=observer)
    return time.perf_counter() - start, result.summary


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_fig8", help="bundled name or TOML path")
    parser.add_argument("--seed", type=int, help="episode seed (default: the scenario's)")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions; the fastest counts")
    parser.add_argument("--video", action="store_true", help="also time rendering the MP4")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    seed = scenario.seed if args.seed is None else args.seed
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        plain, logged = [], []
        for _ in range(args.repeat):
            wall, summary = time_run(scenario, seed, None)
            plain.append(wall)
            wall, logged_summary = time_run(scenario, seed, path)
            logged.append(wall)
            assert logged_summary == summary, "logging changed the run"
        log = read_log(path)
        size = path.stat().st_size
        result = {
            "overhead": min(logged) / min(plain) - 1.0,
            "no_log_wall_s": min(plain),
            "log_wall_s": min(logged),
            "log_bytes": size,
            "ticks": log.ticks,
            "sim_time_s": float(log.times[-1]),
            "scenario": scenario.name,
            "seed": seed,
        }
        if args.video:
            from socs_mj.io.render import render_video

            stats = render_video(log, Path(tmp) / "run.mp4")
            result["video_wall_s"] = stats["wall_s"]
            result["video_frames_per_s"] = stats["frames_per_s"]
            result["video_bytes"] = (Path(tmp) / "run.mp4").stat().st_size
    print(
        f"--no-log   {scenario.name} seed {seed}: {result['sim_time_s']:.1f} s simulated in "
        f"{result['no_log_wall_s']:.2f} s wall (fastest of {args.repeat})"
    )
    print(
        f"with log   {result['log_wall_s']:.2f} s wall: overhead {100 * result['overhead']:.1f}% "
        f"(target <= {100 * OVERHEAD_TARGET:.0f}%)"
    )
    print(
        f"log size   {size / 1e6:.2f} MB for {log.ticks} ticks "
        f"(target <= {SIZE_TARGET_BYTES / 2**20:.0f} MiB)"
    )
    if args.video:
        print(
            f"video      {log.ticks} frames in {result['video_wall_s']:.1f} s wall "
            f"({result['video_frames_per_s']:.0f} frames/s; episode {result['sim_time_s']:.0f} s)"
        )
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
