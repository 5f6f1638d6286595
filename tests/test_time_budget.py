"""benchmarks/time_budget.py accounts for every control tick of a run."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from socs_mj.config import parse_scenario

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "time_budget.py"
spec = importlib.util.spec_from_file_location("time_budget", SCRIPT)
time_budget = importlib.util.module_from_spec(spec)
spec.loader.exec_module(time_budget)

SMALL = """
name = "small"
[arena]
size = [8.0, 8.0]
[robots]
count = 6
[depot]
center = [4.0, 1.0]
size = [3.0, 1.5]
[goal]
center = [4.0, 6.5]
radius = 1.0
[supervisor]
t_max = 60.0
[[particles.clusters]]
center = [2.0, 4.0]
count = 8
spread = 0.4
"""


def test_the_budget_covers_the_whole_run_and_its_speeds_are_possible():
    scenario = parse_scenario(SMALL)
    budget = time_budget.budget(scenario, seed=0)
    result = time_budget.environment(scenario, 0)
    step = result.reset()
    while not step.last():
        step = result.step()
    assert sum(figures["s"] for figures in budget.values()) == pytest.approx(
        result.physics.time(), abs=0.2 * len(budget)
    )
    assert {"forming", "exploiting"} <= set(budget)
    assert budget["forming"]["m"] == 0.0  # the formation's centre waits for its robots
    assert all(figures["m_per_s"] <= scenario.robots.max_speed for figures in budget.values())
