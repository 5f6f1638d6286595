"""examples/: the linear supervisor the learning example trains, run through `socs run
--policy`, and (slow) the learning example end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scenarios import tiny

from socs_mj.cli import main

EXAMPLES = Path(__file__).parent.parent / "examples"
sys.path.insert(0, str(EXAMPLES))
from supervisor_policy import FEATURES, features  # noqa: E402

TINY = tiny("tiny_examples", 4, [(5.6, 2.4), (4.0, 5.0)], t_min=2.0, t_max=10.0, q_min=1)
OBSERVATION = {
    "time": 100.0,
    "distance_to_goal": 5.0,
    "critical_distance": 20.0,
    "collected": 3,
    "capacity": 12.0,
    "distance_to_temporary_goal": -1.0,
    "unexplored": 0.4,
}


def test_the_features_are_ratios_of_the_supervisors_inputs():
    x = features(OBSERVATION, t_max=400.0, diagonal=20.0)
    assert len(x) == len(FEATURES)
    np.testing.assert_allclose(x, [0.25, 0.25, 0.25, 1.0, 0.4, 1.0])  # no goal: far
    past = features({**OBSERVATION, "critical_distance": -3.0}, 400.0, 20.0)
    assert past[1] == 2.0  # past T_max the way home takes all the reach there is


def test_a_saved_policy_runs_through_socs_run(tmp_path, monkeypatch, capsys):
    weights = tmp_path / "weights.json"
    weights.write_text(json.dumps({"weights": [1.0, 0, 0, 0, 0, -0.5]}))  # half of T_max
    monkeypatch.setenv("SOCS_SUPERVISOR_WEIGHTS", str(weights))
    monkeypatch.chdir(EXAMPLES)
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TINY)
    argv = ["run", str(scenario), "--out", str(tmp_path / "out"), "--json", "--no-progress"]
    argv += ["--control", "supervisor", "--policy", "supervisor_policy:policy"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["exploit_switch_time_s"] is not None


@pytest.mark.slow
def test_the_learning_example_runs_end_to_end(tmp_path):
    out = tmp_path / "learned.json"
    argv = [sys.executable, str(EXAMPLES / "learn_supervisor.py"), "--train", "1", "--test"]
    argv += ["2", "--iterations", "1", "--population", "2", "--elite", "1", "--jobs", "2"]
    done = subprocess.run([*argv, "--out", str(out)], capture_output=True, text=True, check=True)
    assert "held-out learned" in done.stdout and "held-out fuzzy" in done.stdout
    saved = json.loads(out.read_text())
    assert len(saved["weights"]) == len(FEATURES) and len(saved["held_out"]["fuzzy_net"]) == 2
