"""benchmarks/generalization.py: which workspaces a run covers, and what it counts."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from socs_mj.analysis.workspaces import generate
from socs_mj.config import parse_scenario
from socs_mj.env.metrics import EpisodeMetrics

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "generalization.py"
spec = importlib.util.spec_from_file_location("generalization", SCRIPT)
generalization = importlib.util.module_from_spec(spec)
spec.loader.exec_module(generalization)


def test_first_shifts_the_workspaces_to_ones_the_default_run_never_shows():
    default = generalization.workspace_runs(["open"], 2, [0])
    held_out = generalization.workspace_runs(["open", "walls"], 2, [3], first=8)
    assert [dict(run.values)["workspace"] for run in default] == [0, 1]
    assert [(dict(r.values)["family"], dict(r.values)["workspace"]) for r in held_out] == [
        ("open", 8),
        ("open", 9),
        ("walls", 8),
        ("walls", 9),
    ]
    assert {run.seed for run in held_out} == {3}
    assert held_out[0].scenario.name == "open-8"


def test_a_negative_first_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as info:
        generalization.main(["--first", "-1"])
    assert info.value.code == 2
    assert "--first must be at least 0" in capsys.readouterr().err


def test_every_workspace_runs_at_every_episode_seed():
    """One seed's medians move by 0.1-0.3 per family from seed to seed: more seeds
    steady them."""
    runs = generalization.workspace_runs(["open"], 2, generalization.seed_list("0-1,5"))
    assert [(dict(r.values)["workspace"], r.seed) for r in runs] == [
        (0, 0),
        (0, 1),
        (0, 5),
        (1, 0),
        (1, 1),
        (1, 5),
    ]


def test_a_bad_seed_list_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as info:
        generalization.main(["--episode-seed", "x"])
    assert info.value.code == 2
    assert "--episode-seed" in capsys.readouterr().err


def test_a_run_counts_what_it_delivered_of_each_placement():
    """The particles of each cluster, in order, counted under its placement."""
    scenario = parse_scenario(generate("walls", 1), "walls-1.toml")
    counts = [cluster.count for cluster in scenario.particles.clusters]
    end = np.full((sum(counts), 2), 0.5)  # all far from the goal...
    end[: counts[0]] = scenario.goal.center  # ...but the first cluster's
    kinds = ["corner", "corner", "obstacle", "obstacle", "wall", "wall"]
    result = SimpleNamespace(
        scenario=scenario, particles_end=end, metrics=EpisodeMetrics(scenario, 0)
    )
    row = generalization.placed_counts(result, kinds)
    assert row["particles_corner"] == counts[0] + counts[1]
    assert row["delivered_corner"] == counts[0]
    assert row["particles_wall"] == counts[4] + counts[5] and row["delivered_wall"] == 0
    assert row["particles_open"] == 0 and row["particles_pocket"] == 0
    rows = [{"particles_total": sum(counts), **row}]
    line = generalization.by_placement(rows, "walls")
    share = counts[0] / (counts[0] + counts[1])
    assert line["corner"].startswith(f"{share:.2f} (") and line["open"] == "-"
