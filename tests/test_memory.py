"""Long runs in one process (issue 12): a sweep's memory does not grow episode by episode."""

from __future__ import annotations

import gc

import psutil
import pytest

from socs_mj.analysis.sweep import Run, episode_row, execute
from socs_mj.config import load_scenario

EPISODES = 100
ALLOWED_GROWTH = 50 * 2**20  # bytes over the size after the first episode


@pytest.mark.slow
def test_a_100_episode_sweep_in_one_process_stays_within_50_mb():
    """Each episode builds a fresh task; nothing of it may outlive the episode (a class-
    level cache once kept every episode's particle swarm and its wall field)."""
    scenario = load_scenario("paper_fig8", {"supervisor.t_min": 1.0, "supervisor.t_max": 3.0})
    process, sizes = psutil.Process(), []

    def measured(run: Run) -> dict:
        row = episode_row(run)
        gc.collect()
        sizes.append(process.memory_info().rss)
        return row

    execute([Run(scenario, seed) for seed in range(EPISODES)], jobs=1, work=measured)
    growth = max(sizes) - sizes[0]
    assert len(sizes) == EPISODES
    assert growth < ALLOWED_GROWTH, f"grew {growth / 2**20:.0f} MB over {EPISODES} episodes"
