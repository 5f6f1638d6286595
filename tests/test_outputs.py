"""No lost or misplaced results (issue 12): outputs are checked before any work, written
aside and moved into place complete; a failed or interrupted run keeps earlier results;
SIGINT and SIGTERM leave a complete, verifiable log."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from scenarios import tiny
from test_cli import refused
from test_mcaplog import SMALL

from socs_mj.cli import main
from socs_mj.cli.signals import Stop
from socs_mj.io.log import read_log

TINY = tiny("tiny_out", 0, [(5.6, 2.4)], t_min=1.0, t_max=2.0, q_min=1)
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def tiny_file(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """A finished `socs run` of the tiny scenario: its output folder."""
    base = tmp_path_factory.mktemp("outputs")
    (base / "tiny.toml").write_text(TINY)
    assert main(["run", str(base / "tiny.toml"), "--out", str(base / "out"), "--no-progress"]) == 0
    return base / "out"


def _fingerprint(folder):
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}


def test_a_run_never_starts_when_its_folder_cannot_be_written(capsys, tiny_file, monkeypatch):
    def no_run(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr("socs_mj.env.rollout.run_episode", no_run)
    for out in ("/proc/x", "/proc/self"):
        assert "--out" in refused(capsys, ["run", str(tiny_file), "--out", out, "--no-log"])


@pytest.mark.parametrize("option", ["--plot", "--timeseries", "--repair", "--video"])
@pytest.mark.parametrize("where", ["/proc/x", "nodir/x"])
def test_replay_outputs_that_cannot_be_written_are_one_line(capsys, logged, option, where):
    line = refused(capsys, ["replay", str(logged / "run.mcap"), option, where + ".out"])
    assert option in line


def test_plot_fuzzy_into_nowhere_is_one_line(capsys):
    assert "--out" in refused(capsys, ["plot-fuzzy", "--out", "/proc/x.png"])


def test_an_output_folder_gets_the_default_name_and_says_so(capsys, tmp_path, logged):
    assert main(["plot-fuzzy", "--out", str(tmp_path)]) == 0
    assert f"written  {tmp_path / 'fuzzy.png'}" in capsys.readouterr().out
    assert (tmp_path / "fuzzy.png").read_bytes()[:8] == PNG
    assert main(["replay", str(logged / "run.mcap"), "--timeseries", str(tmp_path)]) == 0
    assert (tmp_path / "timeseries.png").read_bytes()[:8] == PNG
    bare = tmp_path / "bare"  # no suffix: written exactly there, not at bare.png
    assert main(["plot-fuzzy", "--out", str(bare)]) == 0
    assert bare.read_bytes()[:8] == PNG and not (tmp_path / "bare.png").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_failed_run_keeps_the_previous_run_whole(capsys, tmp_path, logged):
    out = tmp_path / "out"
    out.mkdir()
    for path in logged.iterdir():
        (out / path.name).write_bytes(path.read_bytes())
    before = _fingerprint(out)
    bad = tmp_path / "bad.toml"  # loads, then fails while laying out its particles
    bad.write_text(TINY.replace("[particles]", "[particles]\nradius = 0.06\n").replace(
        "[[particles.points]]", "[[particles.clusters]]\ncenter = [0.01, 0.01]\ncount = 5\n"
        "spread = 0.001\n[[particles.points]]"))  # fmt: skip
    assert "[[particles.clusters]][1]" in refused(capsys, ["run", str(bad), "--out", str(out)])
    assert _fingerprint(out) == before


def test_a_failed_run_leaves_no_folder(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace("[[particles.points]]", "[[particles.clusters]]\n"
        "center = [0.01, 0.01]\ncount = 5\nspread = 0.001\n[[particles.points]]"))  # fmt: skip
    out = tmp_path / "new" / "deeper"
    refused(capsys, ["run", str(bad), "--out", str(out)])
    assert not (tmp_path / "new").exists()


def test_a_good_run_replaces_the_whole_set(tmp_path, tiny_file, logged):
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.mcap").write_bytes((logged / "run.mcap").read_bytes())
    (out / "notes.txt").write_text("keep me")
    assert main(["run", str(tiny_file), "--out", str(out), "--no-log", "--seed", "3"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "run.png", "summary.json"]


def test_stop_waits_for_the_tick_only_inside_a_run():
    stop = Stop()
    with pytest.raises(KeyboardInterrupt):
        stop.handle(signal.SIGTERM, None)
    assert stop.exit_code == 143
    stop = Stop()
    with stop.deferred_to_tick():
        stop.handle(signal.SIGINT, None)  # noted, not raised: the run stops at its tick
        assert stop() and stop.exit_code == 130
        with pytest.raises(KeyboardInterrupt):
            stop.handle(signal.SIGINT, None)  # a second signal stops at once
    assert not stop()


def _interrupted_run(tmp_path, out, signum) -> subprocess.CompletedProcess:
    """`socs run` of SMALL in a subprocess, sent `signum` once it is logging ticks."""
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    argv = [sys.executable, "-m", "socs_mj.cli", "run", str(scenario), "--out", str(out)]
    process = subprocess.Popen(
        argv, env=dict(os.environ, MUJOCO_GL="disable"), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        logs = list(out.glob(".socs-*/run.mcap")) if out.exists() else []
        if logs and logs[0].stat().st_size > 60_000:  # a few flushes: seconds into the run
            break
        time.sleep(0.05)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=120)
    return subprocess.CompletedProcess(argv, process.returncode, stdout, stderr)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_leaves_a_complete_verifiable_run(tmp_path, capsys, logged, signum):
    out = tmp_path / "out"
    done = _interrupted_run(tmp_path, out, signum)
    assert done.returncode == 128 + signum, done.stderr
    assert "interrupted at t=" in done.stderr and "Traceback" not in done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert (out / "run.png").read_bytes()[:8] == PNG
    log = read_log(out / "run.mcap")
    assert log.complete and log.summary == summary
    assert round(float(log.times[-1]), 6) == summary["finish_time_s"]
    assert main(["replay", str(out / "run.mcap"), "--verify", "--json"]) == 0
    assert "verify passed" in capsys.readouterr().err


def test_an_interrupted_run_keeps_earlier_results(tmp_path, logged):
    out = tmp_path / "out"
    out.mkdir()
    for path in logged.iterdir():
        (out / path.name).write_bytes(path.read_bytes())
    before = _fingerprint(out)
    done = _interrupted_run(tmp_path, out, signal.SIGTERM)
    assert done.returncode == 143, done.stderr
    assert f"its files are in {out / 'interrupted'}" in done.stderr
    assert _fingerprint(out) == before
    summary = json.loads((out / "interrupted" / "summary.json").read_text())
    assert summary["interrupted"] is True
