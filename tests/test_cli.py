"""The `socs` command line: help, listing, refusals with exit code 2, and `socs run`."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
from scenarios import tiny

from socs_mj.cli import main
from socs_mj.config import scenario_names

TINY = tiny("tiny_cli", 4, [(5.6, 2.4), (4.0, 5.0)], t_min=2.0, t_max=10.0, q_min=1)

SUMMARY_KEYS = {
    "scenario",
    "seed",
    "finish_time_s",
    "reached_goal",
    "robots_used",
    "particles_total",
    "particles_collected",
    "particles_delivered",
    "gain",
    "penalty",
    "net_score",
    "temporary_goals",
    "path_length_m",
    "exploit_switch_time_s",
}


def refused(capsys, argv: list[str]) -> str:
    """Run the CLI, expect exit code 2 and one clean stderr line; return that line."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["list", "--help"]])
def test_help_exits_zero(capsys, argv):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code in (0, None)
    assert "usage: socs" in capsys.readouterr().out


def test_list_names_every_bundled_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    listed = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert listed == scenario_names()
    assert "paper_fig8" in listed


def test_no_command_is_refused(capsys):
    assert "socs" in refused(capsys, [])


def test_broken_scenario_file_is_refused_in_one_line(capsys, tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(TINY.replace("radius = 1.0", "radius = -1.0"))
    line = refused(capsys, ["run", str(path), "--out", str(tmp_path / "out")])
    assert str(path) in line and "[goal] radius" in line
    assert not (tmp_path / "out").exists()


def test_invalid_toml_is_refused_in_one_line(capsys, tmp_path):
    path = tmp_path / "syntax.toml"
    path.write_text("name = \n[arena\n")
    line = refused(capsys, ["run", str(path), "--out", str(tmp_path / "out")])
    assert str(path) in line


@pytest.mark.parametrize(
    ("setting", "key"),
    [
        ("flock.arc_span_deg=400", "arc_span_deg"),
        ("supervisor.no_such_key=1", "no_such_key"),
        ("supervisor.t_min=500", "t_min"),
        ("no-equals-sign", "no-equals-sign"),
    ],
)
def test_impossible_set_is_refused_in_one_line(capsys, tmp_path, setting, key):
    line = refused(capsys, ["run", "paper_fig8", "--set", setting, "--out", str(tmp_path)])
    assert key in line
    assert list(tmp_path.iterdir()) == []


def test_unknown_scenario_name_is_refused(capsys, tmp_path):
    line = refused(capsys, ["run", "no_such_scenario", "--out", str(tmp_path / "out")])
    assert "no_such_scenario" in line


@pytest.mark.parametrize("seed", ["abc", "-1", "1.5"])
def test_bad_seed_is_refused(capsys, tmp_path, seed):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    line = refused(capsys, ["run", str(path), "--seed", seed, "--out", str(tmp_path / "out")])
    assert "seed" in line
    assert not (tmp_path / "out").exists()


def test_run_writes_summary_and_picture_and_keeps_other_files(capsys, tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["run", str(path), "--seed", "7", "--out", str(out), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "net_score" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= SUMMARY_KEYS
    assert summary["scenario"] == "tiny_cli" and summary["seed"] == 7
    assert summary["particles_total"] == 2
    assert (out / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "notes.txt").read_text() == "keep me"


def test_run_json_prints_the_summary(capsys, tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    assert main(["run", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["seed"] == 4  # the scenario's own seed
    assert printed == json.loads((tmp_path / "out" / "summary.json").read_text())


def test_console_script_is_installed():
    socs = shutil.which("socs")
    assert socs is not None
    result = subprocess.run([socs, "--help"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0
    assert "usage: socs" in result.stdout
