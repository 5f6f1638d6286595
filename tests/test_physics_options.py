"""The physics step is chosen for what the scenes need (socs_mj.config.defaults.timestep):
a whole number of steps per control period at any control rate, and fine enough that
halving it changes the outcome no more than changing the seed does."""

from __future__ import annotations

import math
import statistics

import pytest
from scenarios import small_flock

from socs_mj.analysis.sweep import Run, execute
from socs_mj.config import load_scenario, parse_scenario
from socs_mj.config.defaults import MAX_TIMESTEP_S, timestep
from socs_mj.config.schema import Sim


@pytest.mark.parametrize("control_hz", [1.0, 3.0, 5.0, 7.0, 20.0, 30.0, 50.0, 100.0, 400.0])
def test_the_default_step_is_the_longest_that_divides_the_control_period(control_hz):
    step = timestep(control_hz)
    steps = 1.0 / (control_hz * step)
    assert step <= MAX_TIMESTEP_S * (1 + 1e-12)
    assert steps == pytest.approx(round(steps), abs=1e-9) and round(steps) >= 1
    if round(steps) > 1:  # one step fewer would be longer than the limit
        assert 1.0 / (control_hz * (round(steps) - 1)) > MAX_TIMESTEP_S


def test_a_scenario_without_a_step_gets_the_default_and_one_with_a_step_keeps_it():
    text = small_flock("stepless", 20.0)
    assert parse_scenario(text).sim.timestep == timestep(5.0) == 0.01
    assert Sim().timestep == timestep(Sim().control_hz)  # the schema's plain default agrees
    seven = parse_scenario(text.replace("[robots]", "[sim]\ncontrol_hz = 7.0\n[robots]")).sim
    assert seven.timestep == pytest.approx(1.0 / 105.0) and seven.steps_per_control == 15
    stepped = parse_scenario(text, overrides={"sim.timestep": 0.005})
    assert stepped.sim.timestep == 0.005 and stepped.sim.steps_per_control == 40


def _delivered(scenario, seeds) -> list[float]:
    rows = execute([Run(scenario, seed) for seed in seeds], jobs=2)
    assert all(row["mujoco_warnings"] == {} for row in rows)
    assert max(row["max_penetration_m"] for row in rows) < 0.01
    return [row["particles_delivered"] for row in rows]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_fig8", "fishnet_3d"])
def test_halving_the_step_changes_the_deliveries_less_than_the_seeds_do(name):
    """Over seeds 0-9 the mean delivered at the default step and at half of it differ by
    less than twice their standard error (the seeds' spread)."""
    default = load_scenario(name)
    finer = load_scenario(name, {"sim.timestep": default.sim.timestep / 2})
    seeds = range(10)
    coarse_runs, fine_runs = _delivered(default, seeds), _delivered(finer, seeds)
    error = math.sqrt(
        (statistics.variance(coarse_runs) + statistics.variance(fine_runs)) / len(seeds)
    )
    assert abs(statistics.mean(coarse_runs) - statistics.mean(fine_runs)) < 2 * error
