"""`socs compare` and `socs sweep` on the command line: outputs and refusals."""

from __future__ import annotations

import csv

import pytest
from scenarios import tiny
from test_cli import refused

from socs_mj.cli import main

BATCH_TOML = tiny(
    "tiny_batch", 0, [(1.5, 1.5), (1.8, 1.6), (1.5, 6.5), (1.7, 6.3), (6.5, 6.5), (6.3, 6.7)],
    t_min=10.0, t_max=40.0, q_min=1, goal=(4.0, 4.0), goal_radius=0.7,
)  # fmt: skip


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "tiny_batch.toml"
    path.write_text(BATCH_TOML)
    return str(path)


def read_csv(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_compare_prints_the_table_and_writes_csv_markdown_and_figure(capsys, tmp_path, scenario):
    out = tmp_path / "cmp"
    assert main(["compare", scenario, "--sites", "3", "--seeds", "0,2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| model | scenario | sites | path length (m)" in printed
    assert "| online | tiny_batch | 3 |" in printed and "| tsp | tiny_batch | 3 |" in printed
    assert " of 6 |" in printed
    rows = read_csv(out / "compare.csv")
    assert list(rows[0]) == [
        "scenario", "sites", "model", "seed", "path_length_m",
        "particles_collected", "particles_total", "sites_visited",
    ]  # fmt: skip
    assert [(r["model"], r["seed"]) for r in rows] == [
        ("online", "0"), ("online", "2"), ("tsp", "0"), ("tsp", "2"),
    ]  # fmt: skip
    assert all(r["sites"] == "3" and r["particles_total"] == "6" for r in rows)
    assert all(0 <= int(r["sites_visited"]) <= 3 for r in rows)
    assert "| tsp | tiny_batch | 3 |" in (out / "compare.md").read_text()
    assert (out / "compare.png").read_bytes()[:4] == b"\x89PNG"


def test_sweep_writes_one_row_per_run_and_the_statistics(capsys, tmp_path, scenario):
    out = tmp_path / "sw"
    argv = ["sweep", scenario, "--seeds", "0-1", "--set", "supervisor.alpha=0.3,0.7"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert (
        "| supervisor.alpha | metric | n | median | q1 | q3 | mean | ci_low | ci_high |" in printed
    )
    rows = read_csv(out / "runs.csv")
    assert [(r["supervisor.alpha"], r["seed"]) for r in rows] == [
        ("0.3", "0"), ("0.3", "1"), ("0.7", "0"), ("0.7", "1"),
    ]  # fmt: skip
    assert {"net_score", "temporary_goal_positions", "mujoco_warnings"} <= set(rows[0])
    stats = read_csv(out / "stats.csv")
    assert {(s["supervisor.alpha"], s["metric"]) for s in stats} >= {
        ("0.3", "net_score"), ("0.7", "particles_collected"),
    }  # fmt: skip
    assert all(s["n"] == "2" for s in stats)
    assert (out / "stats.md").read_text().startswith("| supervisor.alpha | metric |")


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sweep", "{s}", "--seeds", "x"], "--seeds"),
        (["sweep", "{s}", "--seeds", "3-1"], "backwards"),
        (["sweep", "{s}", "--jobs", "0"], "--jobs"),
        (["sweep", "{s}", "--backend", "dask"], "--scheduler"),
        (["sweep", "{s}", "--scheduler", "tcp://127.0.0.1:1"], "--backend dask"),
        (["sweep", "{s}", "--set", "supervisor.alpha"], "key=v1"),
        (["sweep", "{s}", "--set", "supervisor.alpha=0.5,9"], "alpha"),
        (["sweep", "{s}", "--set", "no.such_key=1"], "no"),
        (["compare", "{s}", "--sites", "99"], "sites"),
        (["compare", "{s}", "{s}", "--sites", "2", "3", "4"], "one per scenario"),
        (["compare", "no_such_scenario"], "unknown scenario"),
    ],
)
def test_bad_batch_input_is_refused_in_one_line(capsys, tmp_path, scenario, argv, needle):
    out = tmp_path / "untouched"
    line = refused(capsys, [a.format(s=scenario) for a in argv] + ["--out", str(out)])
    assert needle in line
    assert not out.exists()


def test_an_out_path_that_is_a_file_is_refused_and_kept(capsys, tmp_path, scenario):
    target = tmp_path / "file.txt"
    target.write_text("keep me")
    assert "not a directory" in refused(capsys, ["sweep", scenario, "--out", str(target)])
    assert target.read_text() == "keep me"


@pytest.mark.parametrize("command", ["compare", "sweep"])
def test_batch_help_exits_zero(capsys, command):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code in (0, None)
    assert f"usage: socs {command}" in capsys.readouterr().out
