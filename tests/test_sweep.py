"""Sweeps: seeds and grids parsed, statistics, and rows independent of jobs and backend."""

from __future__ import annotations

import numpy as np
import pytest
from scenarios import tiny

from socs_mj.analysis import sweep

SWEEP_TOML = tiny(
    "tiny_sweep", 0, [(1.5, 1.5), (1.8, 1.6), (1.5, 6.5), (6.5, 6.5)],
    t_min=10.0, t_max=30.0, q_min=1, goal=(4.0, 4.0), goal_radius=0.7,
)  # fmt: skip


@pytest.mark.parametrize(
    ("text", "seeds"),
    [
        ("0-9", list(range(10))),
        ("0,3,5", [0, 3, 5]),
        ("4", [4]),
        ("0-2, 7,10-11", [0, 1, 2, 7, 10, 11]),
    ],
)
def test_seeds_take_ranges_and_lists(text, seeds):
    assert sweep.parse_seeds(text) == seeds


@pytest.mark.parametrize(
    ("text", "reason"),
    [("a", "not a seed"), ("-1", "not a seed"), ("", "not a seed"), ("5-2", "backwards"),
     ("1,0-3", "given twice"), ("1-", "not a seed")],
)  # fmt: skip
def test_bad_seeds_are_refused(text, reason):
    with pytest.raises(ValueError, match=reason):
        sweep.parse_seeds(text)


def test_a_grid_reads_typed_values_and_keeps_arrays_whole():
    grid = sweep.parse_grid(
        ["supervisor.alpha=0.3, 0.5", "flock.split=true,false", "depot.center=[1,2],[3, 4]"]
    )
    assert grid == [
        ("supervisor.alpha", [0.3, 0.5]),
        ("flock.split", [True, False]),
        ("depot.center", [[1, 2], [3, 4]]),
    ]
    points = sweep.grid_points(grid)
    assert len(points) == 8
    assert points[0] == (("supervisor.alpha", 0.3), ("flock.split", True), ("depot.center", [1, 2]))
    assert points[1][2] == ("depot.center", [3, 4])  # the last key varies fastest


def test_no_grid_is_one_point():
    assert sweep.grid_points([]) == [()]


@pytest.mark.parametrize(
    ("texts", "reason"),
    [(["supervisor.alpha"], "key=v1"), (["a=1", "a=2"], "given twice")],
)
def test_bad_grids_are_refused(texts, reason):
    with pytest.raises(ValueError, match=reason):
        sweep.parse_grid(texts)


def test_describe_gives_median_quartiles_and_a_bootstrap_interval():
    values = [1.0, 2.0, 3.0, 4.0, 100.0]
    stats = sweep.describe(values)
    assert (stats.n, stats.median, stats.q1, stats.q3) == (5, 3.0, 2.0, 4.0)
    assert stats.mean == pytest.approx(22.0)
    assert stats.ci_low < stats.mean < stats.ci_high
    assert stats.ci_low >= 1.0 and stats.ci_high <= 100.0
    assert sweep.describe(values) == stats  # the bootstrap has its own fixed seed
    same = sweep.describe([7.0] * 4)
    assert same.ci_low == same.ci_high == 7.0


def test_the_bootstrap_interval_narrows_with_more_runs():
    rng = np.random.default_rng(0)
    few, many = sweep.describe(rng.normal(size=10)), sweep.describe(rng.normal(size=1000))
    assert many.ci_high - many.ci_low < few.ci_high - few.ci_low


def test_group_stats_has_one_row_per_group_and_metric():
    rows = [{"a": a, "x": float(x)} for a in (1, 2) for x in range(5)]
    table = sweep.group_stats(rows, ["a"], ["x"])
    assert [(row["a"], row["metric"], row["median"]) for row in table] == [
        (1, "x", 2.0),
        (2, "x", 2.0),
    ]


def test_sweep_runs_validate_every_grid_point(tmp_path):
    from socs_mj.config import ScenarioError

    path = tmp_path / "tiny_sweep.toml"
    path.write_text(SWEEP_TOML)
    grid = sweep.parse_grid(["supervisor.alpha=0.3,7.0"])
    with pytest.raises(ScenarioError, match="alpha"):
        sweep.sweep_runs(str(path), [0], grid)


def test_rows_do_not_depend_on_jobs_or_backend(tmp_path):
    from distributed import LocalCluster

    path = tmp_path / "tiny_sweep.toml"
    path.write_text(SWEEP_TOML)
    runs = sweep.sweep_runs(str(path), range(10), sweep.parse_grid(["supervisor.alpha=0.3,0.7"]))
    assert len(runs) == 20
    one = sweep.execute(runs, jobs=1)
    two = sweep.execute(runs, jobs=2)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = sweep.execute(runs, backend="dask", scheduler=cluster.scheduler_address)
    assert one == two == dask
    assert [row["seed"] for row in one] == list(range(10)) * 2
    assert len({row["path_length_m"] for row in one}) > 1  # the seeds really differ
    merged, columns = sweep.sweep_tables(runs, one)
    assert columns[0] == "supervisor.alpha" and "net_score" in columns
    assert [row["supervisor.alpha"] for row in merged] == [0.3] * 10 + [0.7] * 10


def test_bad_execution_options_are_refused():
    with pytest.raises(ValueError, match="backend"):
        sweep.execute([], backend="ray")
    with pytest.raises(ValueError, match="scheduler"):
        sweep.execute([], backend="dask")
    with pytest.raises(ValueError, match="jobs"):
        sweep.execute([], jobs=0)
