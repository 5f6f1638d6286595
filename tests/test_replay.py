"""`socs replay` and `socs plot-fuzzy`: summary from the log, pictures, --verify, Ctrl-C."""

from __future__ import annotations

import dataclasses
import json

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from test_mcaplog import SMALL

from socs_mj.cli import main
from socs_mj.config import parse_scenario
from socs_mj.env.rollout import run_episode
from socs_mj.io.log import LogWriter, read_log
from socs_mj.io.replay import recompute, verify

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """`socs run` of SMALL with an override, its output directory."""
    base = tmp_path_factory.mktemp("replay")
    scenario = base / "small.toml"
    scenario.write_text(SMALL)
    out = base / "out"
    argv = ["run", str(scenario), "--seed", "2", "--out", str(out), "--no-progress"]
    assert main([*argv, "--set", "flock.cruise_speed=0.3"]) == 0
    return out


def test_run_writes_the_log_and_no_log_turns_it_off(run_dir, tmp_path, capsys):
    assert (run_dir / "run.mcap").stat().st_size > 0
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--no-log", "--no-progress"]) == 0
    assert (out / "summary.json").exists() and not (out / "run.mcap").exists()
    assert "run.mcap" not in capsys.readouterr().out


def test_replay_json_equals_summary_json(run_dir, capsys):
    capsys.readouterr()
    assert main(["replay", str(run_dir / "run.mcap"), "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    printed = json.loads(captured.out)
    assert printed == json.loads((run_dir / "summary.json").read_text())


def _without_summary(source, target) -> None:
    """A copy of a log without its /summary message: replay must rebuild it from the ticks."""
    with open(source, "rb") as stream, open(target, "wb") as out:
        reader, writer = make_reader(stream), Writer(out)
        writer.start(profile=reader.get_header().profile, library="test")
        for attachment in reader.iter_attachments():
            writer.add_attachment(
                attachment.create_time, attachment.log_time, attachment.name,
                attachment.media_type, attachment.data,
            )  # fmt: skip
        for metadata in reader.iter_metadata():
            writer.add_metadata(metadata.name, metadata.metadata)
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic == "/summary":
                continue
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time
            )
        writer.finish()


def test_replay_rebuilds_the_summary_from_the_ticks_alone(run_dir, tmp_path, capsys):
    bare = tmp_path / "no_summary.mcap"
    _without_summary(run_dir / "run.mcap", bare)
    assert read_log(bare).summary is None
    capsys.readouterr()
    assert main(["replay", str(bare), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads((run_dir / "summary.json").read_text())


def test_summary_rebuilt_from_ticks_alone_equals_summary_json(run_dir):
    log = read_log(run_dir / "run.mcap")
    rebuilt, _ = recompute(log)
    assert rebuilt == json.loads((run_dir / "summary.json").read_text())


def test_replay_prints_readable_summary(run_dir, capsys):
    capsys.readouterr()
    assert main(["replay", str(run_dir / "run.mcap")]) == 0
    out = capsys.readouterr().out
    assert "net_score" in out and "small_log" in out


def test_replay_draws_the_run_picture_and_the_time_series(run_dir, tmp_path):
    plot, series = tmp_path / "plot.png", tmp_path / "series.png"
    argv = ["replay", str(run_dir / "run.mcap"), "--plot", str(plot)]
    assert main([*argv, "--timeseries", str(series)]) == 0
    assert plot.read_bytes()[:8] == PNG and series.read_bytes()[:8] == PNG
    # the picture from the log is the run's own picture
    assert plot.read_bytes() == (run_dir / "run.png").read_bytes()


def test_verify_passes_on_a_run_and_notices_a_changed_trajectory(run_dir, capsys):
    capsys.readouterr()
    assert main(["replay", str(run_dir / "run.mcap"), "--verify", "--json"]) == 0
    assert "verify passed" in capsys.readouterr().err
    log = read_log(run_dir / "run.mcap")
    moved = log.particle_xy.copy()
    moved[log.ticks // 2, 0, 0] += 1e-12
    same, why = verify(dataclasses.replace(log, particle_xy=moved))
    assert not same and "particle positions" in why


class _InterruptAt:
    """LogWriter that raises KeyboardInterrupt (as Ctrl-C would) after tick `ticks`."""

    def __init__(self, writer, ticks):
        self.writer, self.ticks, self.seen = writer, ticks, 0

    def on_tick(self, task, physics):
        self.writer.on_tick(task, physics)
        self.seen += 1
        if self.seen == self.ticks:
            raise KeyboardInterrupt

    def close(self, summary):
        self.writer.close(summary)


def test_ctrl_c_still_finishes_the_log_and_the_summary(tmp_path):
    scenario = parse_scenario(SMALL, "small.toml")
    path = tmp_path / "run.mcap"
    result = run_episode(scenario, 1, observer=_InterruptAt(LogWriter(path, scenario, 1), 40))
    assert result.interrupted and result.summary["interrupted"] is True
    log = read_log(path)
    assert log.complete and log.ticks == 40
    assert log.summary == result.summary
    assert round(float(log.times[-1]), 6) == result.summary["finish_time_s"]


def test_plot_fuzzy_draws_figure_7(tmp_path, capsys):
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    out = tmp_path / "fuzzy.png"
    assert main(["plot-fuzzy", str(scenario), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG
    assert main(["plot-fuzzy", "no_such_scenario", "--out", str(out)]) == 2
