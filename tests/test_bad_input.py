"""Hostile input (issue 12): every reproduction ends in one line and exit code 2, or runs
correctly; none gives a traceback or a hang, and none leaves a file behind."""

from __future__ import annotations

import os
import time

import pytest
from scenarios import tiny
from test_cli import refused

from socs_mj.analysis.sweep import parse_seeds
from socs_mj.cli import main
from socs_mj.config import ScenarioError, load_scenario, parse_override
from socs_mj.core.resources import tasks_dir

FIG8 = (tasks_dir() / "paper_fig8.toml").read_text()
FISHNET = (tasks_dir() / "fishnet_3d.toml").read_text()
TINY = tiny("tiny_bad", 0, [(5.6, 2.4)], t_min=1.0, t_max=2.0, q_min=1)

# (--set overrides on paper_fig8, a fragment the one line must name)
BAD_SETS = {
    "t_max overflows": (["supervisor.t_max=1e308"], "[supervisor] t_max"),
    "t_max too long": (["supervisor.t_max=500000"], "at most 100000 s"),
    "radius 1e-300": (["robots.radius=1e-300"], "[robots] radius"),
    "radius 1e-9": (["robots.radius=1e-9"], "[robots] radius"),
    "arena 1e12": (["arena.size=[1e12, 1e12]"], "[arena] size"),
    "arena 1e308": (["arena.size=[1e308, 1e308]"], "[arena] size"),
    "arena 500 m": (["arena.size=[500.0, 500.0]"], "at most 100 m a side"),
    "depot at the centre": (["depot.center=[10, 10]"], "arena's centre"),
    "one initial robot": (["robots.initial=1"], "[robots] initial"),
    "one robot": (["robots.count=1"], "[robots] count"),
    "1e9 rays": (["robots.sensors.rays=1000000000"], "[robots.sensors] rays"),
    "1e7 rays": (["robots.sensors.rays=10000000"], "[robots.sensors] rays"),
    "1e8 particles": (
        ["particles.clusters=[{center = [3.0, 3.0], count = 100000000, spread = 1.0}]"],
        "[[particles.clusters]][1] count",
    ),
    "1e-300 s steps": (["sim.timestep=1e-300", "sim.control_hz=1e298"], "[sim]"),
    "1e-5 s steps": (["sim.timestep=1e-5", "sim.control_hz=1000"], "[sim] timestep"),
    "5000 digits": ([f"robots.count={'1' * 5000}"], "4300 digits"),
    "deep value": ([f"robots.count={'[' * 600}{']' * 600}"], "nested deeper"),
    "100k name": ([f"name={'x' * 100_000}"], "plain word"),
    "name climbs out": (["name=../../../tmp/x"], "plain word"),
    "absolute name": (["name=/tmp/x"], "plain word"),
    "seed in the file": ([f"seed={'9' * 5000}"], "4300 digits"),
    "robots 1e6 m/s": (["robots.max_speed=1e6", "flock.cruise_speed=1e6"], "radius 0.15 m"),
    "particles 100 m/s": (["particles.max_speed=100"], "[particles] max_speed"),
    "10000-part key": ([".".join(["a"] * 10_000) + "=1"], "dotted parts"),
}


@pytest.mark.parametrize(("sets", "named"), BAD_SETS.values(), ids=BAD_SETS.keys())
def test_every_bad_setting_is_one_line_and_exit_2(capsys, tmp_path, sets, named):
    argv = ["run", "paper_fig8", "--out", str(tmp_path / "out"), "--no-progress"]
    line = refused(capsys, argv + [f"--set={s}" for s in sets])
    assert named in line
    assert len(line) < 600  # a long input is echoed cut short
    assert not (tmp_path / "out").exists()


# (the bad file, a fragment the one line must name)
BAD_FILES = {
    "500 nested arrays": (FIG8 + "x = " + "[" * 500 + "]" * 500 + "\n", "nested deeper"),
    "10,000 dotted parts": (FIG8 + "[" + ".".join(["a"] * 10_000) + "]\n", "nested deeper"),
    "3D z of 1e308": (FISHNET.replace("[24.0, 16.0, 8.0]", "[24.0, 16.0, 1e308]"), "[arena] size"),
    "flat triangle": (
        FIG8 + "[[obstacles]]\npolygon = [[1.0, 10.0], [2.0, 10.0], [3.0, 10.000000000001]]\n",
        "almost no area",
    ),
    "huge integer": ("rays = " + "7" * 5000 + "\n" + FIG8, "longer than 4300 digits"),
    "10 MB key": ("k" * 10_000_000 + " = 1\n" + FIG8, "(10000000 characters): unknown key"),
    "control characters": (
        FIG8.replace('name = "paper_fig8"', 'name = "a\\u001b[31mred"'),
        r"a\x1b[31mred",
    ),
}


@pytest.mark.parametrize(("text", "named"), BAD_FILES.values(), ids=BAD_FILES.keys())
def test_every_bad_file_is_one_line_and_exit_2(capsys, tmp_path, text, named):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    line = refused(capsys, ["run", str(path), "--out", str(tmp_path / "out")])
    assert named in line
    assert "\x1b" not in line and len(line) < 600
    assert not (tmp_path / "out").exists()


def test_a_limit_names_the_value_exactly():
    with pytest.raises(ScenarioError, match=r"must be <= 1, got 1\.0000001"):
        load_scenario("paper_fig8", {"supervisor.alpha": 1.0000001})


@pytest.mark.parametrize(
    ("make", "what"),
    [
        (lambda p: p.mkdir(), "is a directory"),
        (lambda p: os.mkfifo(p), "is a FIFO"),
    ],
)
def test_a_scenario_that_is_no_regular_file_says_what_it_is(capsys, tmp_path, make, what):
    path = tmp_path / "scenario.toml"
    make(path)
    assert what in refused(capsys, ["run", str(path)])


def test_dev_null_is_a_device_not_a_missing_file(capsys):
    assert "is a character device" in refused(capsys, ["run", "/dev/null"])


def test_the_set_of_a_huge_integer_is_refused_by_the_parser():
    with pytest.raises(ScenarioError, match="4300 digits"):
        parse_override("robots.count=" + "1" * 5000)


@pytest.mark.parametrize("seed", [str(2**32), str(2**70)])
def test_any_non_negative_seed_runs(capsys, tmp_path, seed):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    out = tmp_path / "out"
    assert main(["run", str(path), "--seed", seed, "--out", str(out), "--no-log"]) == 0
    assert f'"seed": {seed}' in (out / "summary.json").read_text()
    path.write_text(TINY.replace("seed = 0", f"seed = {seed}"))
    assert main(["run", str(path), "--json", "--out", str(out), "--no-log"]) == 0
    assert f'"seed": {seed}' in capsys.readouterr().out


def test_big_seeds_sweep(tmp_path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    big = 2**40
    assert main(["sweep", str(path), "--seeds", f"{big}-{big + 1}", "--no-progress"]) == 0
    assert "| particles_delivered | 2 |" in capsys.readouterr().out


def test_seed_ranges_are_counted_before_they_are_laid_out():
    with pytest.raises(ValueError, match="at most"):
        parse_seeds("0-99999999999")
    start = time.perf_counter()
    assert len(parse_seeds("0-100000")) == 100_001
    with pytest.raises(ValueError, match="given twice"):
        parse_seeds("0-20000,20000")
    assert time.perf_counter() - start < 1.0  # the duplicate check is linear


@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_a_huge_seed_range_is_one_line(capsys, command):
    assert "at most" in refused(capsys, [command, "paper_fig8", "--seeds", "0-99999999999"])
