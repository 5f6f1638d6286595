"""A linear supervisor for `supervisor` mode, as examples/learn_supervisor.py trains it.

It exploits when the critical distance or the capacity force it (eq. 3-4, as every
built-in supervisor does) or when `weights · features > 0`, and leaves the temporary
goals to the built-in explorer. Run a trained one from this folder:

    socs run paper_fig8 --control supervisor --policy supervisor_policy:policy

The weights come from $SOCS_SUPERVISOR_WEIGHTS, else learned_supervisor.json beside
this file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

FEATURES = ("t/T_max", "D/D_C", "Q/C", "temporary goal/diagonal", "unexplored", "bias")
WEIGHTS_FILE = Path(__file__).with_name("learned_supervisor.json")


def features(observation, t_max: float, diagonal: float) -> np.ndarray:
    """The decision's inputs, each about 0 to 1: elapsed time, how much of the reach
    the way home takes, how full the cage is, how far the temporary goal is (1 when
    there is none) and the share still unexplored; then a constant."""
    d, d_c = float(observation["distance_to_goal"]), float(observation["critical_distance"])
    q, c = float(observation["collected"]), float(observation["capacity"])
    goal = float(observation["distance_to_temporary_goal"])
    return np.array(
        [
            float(observation["time"]) / t_max,
            min(d / d_c, 2.0) if d_c > 0 else 2.0,
            q / c if c > 0 else 1.0,
            goal / diagonal if goal >= 0 else 1.0,
            float(observation["unexplored"]),
            1.0,
        ]
    )


class LinearSupervisor:
    """Exploit when forced (D >= D_C or Q >= C(N)) or when weights · features > 0."""

    def __init__(self, env, weights):
        scenario = env.task.scenario
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.shape != (len(FEATURES),):
            raise ValueError(f"{len(FEATURES)} weights, one per feature {FEATURES}")
        self.t_max = scenario.supervisor.t_max
        self.diagonal = float(np.hypot(*scenario.arena.size[:2]))

    def __call__(self, step) -> np.ndarray:
        x = features(step.observation, self.t_max, self.diagonal)
        forced = x[1] >= 1.0 or x[2] >= 1.0
        return np.array([int(forced or self.weights @ x > 0.0), 0])


def policy(env) -> LinearSupervisor:
    """The factory `socs run --policy supervisor_policy:policy` calls."""
    path = Path(os.environ.get("SOCS_SUPERVISOR_WEIGHTS", WEIGHTS_FILE))
    return LinearSupervisor(env, json.loads(path.read_text())["weights"])
