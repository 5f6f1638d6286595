"""`socs run --control supervisor --policy MODULE:FACTORY`: a user's policy runs with
the usual outputs, and a broken one ends the run with one line and exit code 2,
keeping what was written."""

from __future__ import annotations

import json
import sys
import textwrap

import pytest
from scenarios import tiny

from socs_mj.cli import main

# 8 x 8 m and 3 robots: a run of at most 20 s.
TINY = tiny("tiny_policy", 4, [(5.6, 2.4), (4.0, 5.0)], t_min=2.0, t_max=10.0, q_min=1)
POLICIES = '''
import numpy as np

def late(env):
    """Explores for 3 s (6 periods of 0.5 s), then exploits."""
    return lambda step: np.array([int(float(step.observation["time"]) > 2.9), 0])

def nan_at_2(env):
    return lambda step: np.array([np.nan if float(step.observation["time"]) >= 2 else 0, 0])

def wrong_shape(env):
    return lambda step: np.zeros(3)

def raises(env):
    def act(step):
        raise RuntimeError("policy exploded\\nwith a second line")
    return act

def broken_factory(env):
    raise KeyError("weights.npz")

NOT_CALLABLE = 3
'''


@pytest.fixture
def policies(tmp_path, monkeypatch):
    """A policy module in the current folder, where `socs run` looks first."""
    name = f"user_policies_{tmp_path.name}"  # a fresh module for each test
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(POLICIES))
    monkeypatch.chdir(tmp_path)
    return name


def run(out, *extra) -> int:
    scenario = out.parent / "tiny_policy.toml"
    scenario.write_text(TINY)
    return main(["run", str(scenario), "--out", str(out), "--no-progress", *extra])


def test_a_users_policy_runs_with_summary_picture_and_log(tmp_path, policies, capsys):
    out = tmp_path / "late"
    assert run(out, "--control", "supervisor", "--policy", f"{policies}:late", "--json") == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["exploit_switch_time_s"] == 3.0  # the policy's time, not the built-in 0 s
    assert summary["control"] == "supervisor" and summary["policy"] == f"{policies}:late"
    assert sorted(p.name for p in out.iterdir()) == ["run.mcap", "run.png", "summary.json"]
    assert main(["replay", str(out / "run.mcap"), "--json", "--verify"]) == 0
    out_err = capsys.readouterr()
    assert json.loads(out_err.out) == summary  # the log has every control tick
    assert "verify passed" in out_err.err  # re-run with the same policy


def test_verify_says_when_it_cannot_re_run_a_runs_policy(tmp_path, policies, capsys):
    out = tmp_path / "late"
    assert run(out, "--control", "supervisor", "--policy", f"{policies}:late") == 0
    (tmp_path / f"{policies}.py").unlink()  # the policy is gone
    sys.modules.pop(policies, None)
    capsys.readouterr()
    assert main(["replay", str(out / "run.mcap"), "--verify"]) == 1
    err = capsys.readouterr().err
    why = f"verify FAILED: cannot re-run the policy that drove the run: cannot import {policies!r}"
    assert why in err


def test_supervisor_mode_without_a_policy_is_the_built_in_supervisor(tmp_path, capsys):
    assert run(tmp_path / "auto", "--json") == 0
    auto = json.loads(capsys.readouterr().out)
    assert run(tmp_path / "mode", "--json", "--control", "supervisor") == 0
    mode = json.loads(capsys.readouterr().out)
    assert mode.pop("control") == "supervisor"
    assert mode.pop("policy") == "socs_mj.env.policies:SupervisorPolicy"
    assert mode == auto


@pytest.mark.parametrize(
    "factory, message",
    [
        ("nan_at_2", "--policy: a supervisor action must be two finite numbers"),
        ("wrong_shape", "--policy: a supervisor action has shape (2,)"),
        ("raises", "--policy: the policy raised RuntimeError: policy exploded (at t=0.0 s)"),
        ("broken_factory", "--policy: making the policy failed: KeyError: 'weights.npz'"),
    ],
)
def test_a_broken_policy_ends_the_run_with_one_line_and_keeps_its_files(
    tmp_path, policies, capsys, factory, message
):
    out = tmp_path / "out"
    assert run(out, "--control", "supervisor", "--policy", f"{policies}:late") == 0
    earlier = (out / "summary.json").read_text()
    capsys.readouterr()
    assert run(out, "--control", "supervisor", "--policy", f"{policies}:{factory}") == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and err[0].startswith("socs run: tiny_policy")  # what it loaded
    assert message in err[1] and "Traceback" not in err[1]
    assert (out / "summary.json").read_text() == earlier  # the earlier run stays whole
    failed = json.loads((out / "faulted" / "summary.json").read_text())
    assert failed["policy_error"] in err[1]
    assert main(["replay", str(out / "faulted" / "run.mcap"), "--json"]) == 0  # a valid log


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policy", "socs_mj.env.policies:SupervisorPolicy"], "needs --control supervisor"),
        (["--control", "supervisor", "--policy", "no_colon"], "is not MODULE:FACTORY"),
        (["--control", "supervisor", "--policy", "no_such_module:f"], "cannot import"),
        (["--control", "supervisor", "--policy", "{mod}:NOT_CALLABLE"], "no callable"),
        (["--control", "supervisor", "--policy", "{mod}:missing"], "no callable 'missing'"),
    ],
)
def test_a_policy_that_cannot_be_loaded_is_refused_before_the_run(
    tmp_path, policies, capsys, argv, message
):
    out = tmp_path / "never"
    assert run(out, *(a.format(mod=policies) for a in argv)) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("socs run: --policy: ") and message in err[0]
    assert not out.exists()
