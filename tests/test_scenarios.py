"""Every bundled scenario (tasks/*.toml) loads, compiles, steps cleanly and is deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from socs_mj.config import load_scenario
from socs_mj.core.resources import tasks_dir
from socs_mj.env.task import environment, initial_particles

STEPS = 100
SCENARIO_FILES = sorted(tasks_dir().glob("*.toml"))


def test_there_are_bundled_scenarios():
    assert "paper_fig8" in [path.stem for path in SCENARIO_FILES]


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda path: path.stem)
def test_scenario_steps_cleanly_and_deterministically(path):
    scenario = load_scenario(path)
    seed = scenario.seed
    first, second = environment(scenario, seed), environment(scenario, seed)
    a, b = first.reset(), second.reset()
    np.testing.assert_array_equal(first.physics.particle_xy(), initial_particles(scenario, seed))
    for _ in range(STEPS):
        assert list(a.observation) == list(b.observation)
        for key, value in a.observation.items():
            assert np.isfinite(value).all(), key
            np.testing.assert_array_equal(value, b.observation[key], err_msg=key)
        if a.last():
            break
        a, b = first.step(), second.step()
    assert first.physics.time() > 0.0
    np.testing.assert_array_equal(first.physics.data.qpos, second.physics.data.qpos)
    assert first.physics.warnings() == {}
    assert second.physics.warnings() == {}


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda path: path.stem)
def test_a_different_seed_gives_a_different_particle_layout(path):
    scenario = load_scenario(path)
    if not scenario.particles.clusters:
        pytest.skip("only explicit particle positions: the layout does not depend on the seed")
    seeds = (scenario.seed, scenario.seed, scenario.seed + 1)
    layouts = [initial_particles(scenario, seed) for seed in seeds]  # what reset lays out
    np.testing.assert_array_equal(layouts[0], layouts[1])
    assert not np.allclose(layouts[0], layouts[2])
