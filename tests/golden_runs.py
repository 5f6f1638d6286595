"""Golden runs: every bundled task at a few seeds, recorded before a refactor.

A refactor must leave them bit-identical (tests/test_golden.py). Each record holds
the run's summary.json and a SHA-256 digest of the exact state (robot and particle
positions and velocities, and the commands) at every control tick, so a change that
the summary's rounding would hide still shows. A change of behaviour made on purpose
re-records them (`python tests/golden_runs.py [TASK ...]`, which also re-records the
small logs in golden/logs/) in its own commit and says why. The logs in
golden/logs/pre_redesign/ were written before the layered redesign and stay as they
are: they must still read.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

GOLDEN_DIR = Path(__file__).parent / "golden"
SEEDS = (0, 1, 2)
TOUR_CASES = (("table2_7", 0), ("split_merge", 0))  # the offline TSP baseline, too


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


LOG_CASES = {  # small logs of the current behaviour that must re-simulate exactly
    "narrow_passage-0": ("narrow_passage", 0, {}),
    "fishnet_3d-short-0": (
        "fishnet_3d",
        0,
        {
            "supervisor.t_max": 12.0,
            "supervisor.t_min": 6.0,
            "particles.clusters": [{"center": [6.0, 8.0, 5.0], "count": 20, "spread": 0.7}],
        },
    ),
}


def record_logs() -> None:
    """Write the LOG_CASES logs with the current code (tests/golden/logs/)."""
    from socs_mj.config import load_scenario
    from socs_mj.env.rollout import run_episode
    from socs_mj.io.log import LogWriter

    for name, (task, seed, overrides) in LOG_CASES.items():
        scenario = load_scenario(task, overrides or None)
        path = GOLDEN_DIR / "logs" / f"{name}.mcap"
        run_episode(scenario, seed, observer=LogWriter(path, scenario, seed, overrides))
        print("log", path.name, flush=True)


def golden_cases() -> list[tuple[str, int, str]]:
    """(task, seed, model): every bundled task online at SEEDS, and the tour cases."""
    online = [(task, seed, "online") for task in golden_tasks() for seed in SEEDS]
    return online + [(task, seed, "tsp") for task, seed in TOUR_CASES]


def golden_path(task: str, seed: int, model: str = "online") -> Path:
    name = f"{task}-{seed}" if model == "online" else f"{task}-{model}-{seed}"
    return GOLDEN_DIR / f"{name}.json"


def golden_run(task: str, seed: int, model: str = "online") -> dict:
    """The record of one run: its summary and the digest of its trajectory.

    The TSP baseline tours as many sites as the task has particle clusters.
    """
    from socs_mj.analysis.baselines.tsp import tsp_explorer_factory
    from socs_mj.config import load_scenario
    from socs_mj.env.rollout import run_episode

    scenario = load_scenario(task)
    explorer = None
    if model == "tsp":
        explorer = tsp_explorer_factory(scenario, seed, len(scenario.particles.clusters))
    digest = TrajectoryDigest()
    result = run_episode(scenario, seed, observer=digest, explorer_factory=explorer)
    return {
        "task": task,
        "seed": seed,
        "model": model,
        "ticks": digest.ticks,
        "trajectory_sha256": digest.hash.hexdigest(),
        "summary": result.summary,
    }


def record(cases=None) -> None:
    """Write the golden records of `cases` (default: every golden case)."""
    GOLDEN_DIR.mkdir(exist_ok=True)
    for task, seed, model in cases or golden_cases():
        run = golden_run(task, seed, model)
        text = json.dumps(run, indent=1, sort_keys=True) + "\n"
        golden_path(task, seed, model).write_text(text)
        print(task, seed, model, run["ticks"], run["summary"]["particles_delivered"], flush=True)


if __name__ == "__main__":
    chosen = [case for case in golden_cases() if not sys.argv[1:] or case[0] in sys.argv[1:]]
    record(chosen)
    record_logs()
