"""benchmarks/wall_capture.py: one cluster against a wall, what a run counts."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from socs_mj.core.geometry import point_in_polygon

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "wall_capture.py"
spec = importlib.util.spec_from_file_location("wall_capture", SCRIPT)
wall_capture = importlib.util.module_from_spec(spec)
spec.loader.exec_module(wall_capture)


def test_every_placement_runs_at_every_seed_with_its_cluster_against_a_wall():
    runs = wall_capture.placement_runs(2)
    assert [(dict(r.values)["placement"], r.seed) for r in runs] == [
        (placement, seed) for placement in ("wall", "off", "corner") for seed in (0, 1)
    ]
    for run in runs:
        scenario = run.scenario
        (cluster,) = scenario.particles.clusters
        centre, size = np.asarray(cluster.center), np.asarray(scenario.arena.size)
        assert np.minimum(centre, size - centre).min() < 1.0  # within reach of a wall
        assert not scenario.obstacles  # an open arena: the wall is all there is


def test_a_run_reports_its_shares_and_whether_it_swept():
    (run,) = [r for r in wall_capture.placement_runs(1) if dict(r.values)["placement"] == "wall"]
    row = wall_capture.capture_row(run)
    assert 0.0 <= row["delivered_share"] <= 1.0 and 0.0 <= row["collected_share"] <= 1.0
    assert isinstance(row["swept"], bool)
    figures = wall_capture.figures([row, {**row, "delivered_share": 0.0}], "wall")
    assert figures["runs"] == 2
    assert figures["delivered_median"] == pytest.approx(row["delivered_share"] / 2, abs=1e-3)


def test_no_seeds_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as info:
        wall_capture.main(["--seeds", "0"])
    assert info.value.code == 2
    assert "--seeds and --jobs must be at least 1" in capsys.readouterr().err


def test_pockets_put_the_cluster_inside_a_u_pocket_open_to_the_south():
    runs = wall_capture.placement_runs(1, pockets=True)
    names = [dict(run.values)["placement"] for run in runs]
    assert names == ["wall", "off", "corner", "pocket20", "pocket26", "pocket32"]
    for run, inner in zip(runs[3:], (2.0, 2.6, 3.2), strict=True):
        (pocket,) = run.scenario.obstacles
        (cluster,) = run.scenario.particles.clusters
        polygon = np.asarray(pocket.polygon)
        left, inside_left, inside_right, right = sorted(set(np.round(polygon[:, 0], 2)))
        bottom, top = polygon[:, 1].min(), polygon[:, 1].max()
        x, y = cluster.center
        assert inside_right - inside_left == pytest.approx(inner, abs=0.02)
        assert inside_left < x < inside_right and bottom < y < top - wall_capture.POCKET_WALL
        assert point_in_polygon(np.array([[x, top - 0.1]]), polygon).all()  # its back
        assert not point_in_polygon(np.array([[x, bottom + 0.05]]), polygon).any()  # its mouth
        assert point_in_polygon(np.array([[left + 0.1, y], [right - 0.1, y]]), polygon).all()
