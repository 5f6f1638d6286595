"""Golden runs: every bundled task at seeds 0-2 gives exactly the recorded run.

The records (tests/golden/*.json, written by tests/golden_runs.py) hold the current
behaviour; a refactor must leave them bit-identical, and a change of behaviour made on
purpose re-records them in its own commit. The small logs in tests/golden/logs/ must
re-simulate exactly (`socs replay --verify`); those written before the layered
redesign (pre_redesign/) must still read.
"""

from __future__ import annotations

import json
import shutil

import cloudpickle
import golden_runs
import pytest
from golden_runs import golden_cases, golden_path, golden_run
from joblib import Parallel, delayed, parallel_config

from socs_mj.cli import main
from socs_mj.io.log import read_log

LOGS = sorted((golden_runs.GOLDEN_DIR / "logs").glob("*.mcap"))
OLD_LOGS = sorted((golden_runs.GOLDEN_DIR / "logs" / "pre_redesign").glob("*.mcap"))
CASES = golden_cases()


@pytest.fixture(scope="module")
def fresh_runs() -> dict:
    """Every golden case run again, two at a time (the workers get this module by value)."""
    cloudpickle.register_pickle_by_value(golden_runs)
    try:
        with parallel_config(backend="loky"):
            runs = Parallel(n_jobs=2)(delayed(golden_run)(*case) for case in CASES)
    finally:
        cloudpickle.unregister_pickle_by_value(golden_runs)
    return {(run["task"], run["seed"], run["model"]): run for run in runs}


def test_every_bundled_task_has_its_golden_records():
    assert all(golden_path(*case).is_file() for case in CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda case: "-".join(map(str, case)))
def test_the_run_is_bit_identical_to_its_golden_record(case, fresh_runs):
    recorded = json.loads(golden_path(*case).read_text())
    fresh = json.loads(json.dumps(fresh_runs[case]))  # the same JSON round trip
    assert fresh["summary"] == recorded["summary"]
    assert fresh["ticks"] == recorded["ticks"]
    assert fresh["trajectory_sha256"] == recorded["trajectory_sha256"]


@pytest.mark.parametrize("log", LOGS, ids=lambda path: path.stem)
def test_a_log_of_the_current_behaviour_replays_and_verifies(log, capsys):
    assert main(["replay", str(log), "--json", "--verify"]) == 0
    assert "verify passed" in capsys.readouterr().err


@pytest.mark.parametrize("log", OLD_LOGS, ids=lambda path: path.stem)
def test_a_log_written_before_the_redesign_still_reads(log, capsys):
    assert main(["replay", str(log), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == read_log(log).summary  # the run's own summary, as written


def test_a_cut_log_still_verifies_its_ticks(tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    shutil.copy(LOGS[0], cut)
    data = cut.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["replay", str(cut), "--verify"]) == 0
    err = capsys.readouterr().err
    assert "cut short" in err and "verify passed" in err
