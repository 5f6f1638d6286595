"""Where a run's particles ended (socs_mj.analysis.fates)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scenarios import tiny

from socs_mj.analysis.fates import FATES, WALL_BAND, particle_fates
from socs_mj.config import parse_scenario
from socs_mj.env.metrics import EpisodeMetrics
from socs_mj.env.rollout import run_episode

WALL = [(2.0, 2.0), (3.0, 2.0), (3.0, 3.0), (2.0, 3.0)]


def ended(points, collected, sensed) -> SimpleNamespace:
    """A run that left its particles at `points`, with `collected` carried 1 m."""
    scenario = parse_scenario(tiny("fates", 0, points, 10.0, 60.0, 1, obstacles=[WALL]))
    metrics = EpisodeMetrics(scenario, 0)
    metrics.ever_collected = np.array(collected)
    end = np.array(points)
    return SimpleNamespace(
        scenario=scenario, metrics=metrics, particles_end=end, particles_sensed=np.array(sensed)
    )


def test_every_particle_has_one_fate():
    points = [
        (4.0, 5.2),  # in the goal
        (6.0, 6.0),  # carried, then let go in the open
        (7.8, 6.0),  # 0.2 m off the east wall
        (3.0 + WALL_BAND / 2, 2.5),  # against the obstacle
        (5.5, 2.5),  # in the open, sensed, never caged
        (4.1, 4.8),  # in the goal, though it was carried
        (5.6, 3.5),  # in the open, never sensed
    ]
    collected = [False, True, False, False, False, True, False]
    sensed = [True, True, False, True, True, True, False]
    fates = particle_fates(ended(points, collected, sensed))
    assert fates == {
        "delivered": 2,
        "lost_after_collection": 1,
        "left_at_walls": 2,
        "never_sensed": 1,
        "sensed_not_collected": 1,
    }


def test_a_run_that_does_not_record_what_was_sensed_is_refused():
    run = ended([(5.5, 2.5)], [False], [True])
    run.particles_sensed = None
    with pytest.raises(ValueError, match="sensed"):
        particle_fates(run)


def test_a_whole_run_accounts_for_all_its_particles():
    scenario = parse_scenario(tiny("whole", 0, [(2.0, 6.0), (7.7, 7.7), (5.0, 3.0)], 5, 30, 1))
    fates = particle_fates(run_episode(scenario, 0))
    assert set(fates) == set(FATES)
    assert sum(fates.values()) == scenario.particles_total
    assert fates["left_at_walls"] >= 1  # the corner particle at (7.7, 7.7)
