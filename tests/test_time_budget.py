"""benchmarks/time_budget.py accounts for every control tick of a run."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from scenarios import small_flock

from socs_mj.config import parse_scenario

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "time_budget.py"
spec = importlib.util.spec_from_file_location("time_budget", SCRIPT)
time_budget = importlib.util.module_from_spec(spec)
spec.loader.exec_module(time_budget)


def test_the_budget_covers_the_whole_run_and_its_speeds_are_possible():
    scenario = parse_scenario(small_flock("small", 60.0))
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
