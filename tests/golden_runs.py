"""Golden runs: every bundled task at a few seeds, recorded before a refactor.

A refactor must leave them bit-identical (tests/test_golden.py). Each record holds
the run's summary.json and a SHA-256 digest of the exact state (robot and particle
positions and velocities, and the commands) at every control tick, so a change that
the summary's rounding would hide still shows. A change of behaviour made on purpose
re-records them (`python tests/golden_runs.py`) in its own commit and says why.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

GOLDEN_DIR = Path(__file__).parent / "golden"
SEEDS = (0, 1, 2)


class TrajectoryDigest:
    """Run observer hashing the full physics state after every control tick."""

    def __init__(self):
        self.hash = hashlib.sha256()
        self.ticks = 0

    def on_tick(self, task, physics) -> None:
        data = physics.data
        for array in (data.qpos, data.qvel, data.ctrl, data.sensordata):
            self.hash.update(array.tobytes())
        self.ticks += 1

    def close(self, summary) -> None:
        del summary


def golden_tasks() -> list[str]:
    from socs_mj.config import scenario_names

    return scenario_names()


def golden_path(task: str, seed: int) -> Path:
    return GOLDEN_DIR / f"{task}-{seed}.json"


def golden_run(task: str, seed: int) -> dict:
    """The record of one run: its summary and the digest of its trajectory."""
    from socs_mj.config import load_scenario
    from socs_mj.env.rollout import run_episode

    digest = TrajectoryDigest()
    result = run_episode(load_scenario(task), seed, observer=digest)
    return {
        "task": task,
        "seed": seed,
        "ticks": digest.ticks,
        "trajectory_sha256": digest.hash.hexdigest(),
        "summary": result.summary,
    }


def record(tasks=None) -> None:
    """Write every golden record (all bundled tasks at SEEDS)."""
    GOLDEN_DIR.mkdir(exist_ok=True)
    for task in tasks or golden_tasks():
        for seed in SEEDS:
            run = golden_run(task, seed)
            golden_path(task, seed).write_text(json.dumps(run, indent=1, sort_keys=True) + "\n")
            print(task, seed, run["ticks"], run["summary"]["particles_delivered"], flush=True)


if __name__ == "__main__":
    record(sys.argv[1:] or None)
