"""Checked logs (issue 12): chunk CRCs are validated, corruption is reported as corruption
with the time from which the log is unusable, and no tick read back is non-finite."""

from __future__ import annotations

import random

import numpy as np
import pytest
from mcap.reader import make_reader
from test_golden import OLD_LOGS

from socs_mj.cli import main
from socs_mj.io.log import LogError, read_log
from socs_mj.io.log.integrity import first_invalid_tick
from socs_mj.io.replay import log_summary

GOLDEN = OLD_LOGS[-1]  # narrow_passage-0, recorded by the code before the redesign


def _flipped(data: bytes, bits: int, seed: int, start: float = 0.0) -> bytes:
    """`data` with `bits` random bits flipped after the fraction `start` of it."""
    rng, out = random.Random(seed), bytearray(data)
    for _ in range(bits):
        i = rng.randrange(int(len(out) * start), len(out))
        out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


def test_twenty_flipped_bits_are_reported_as_corruption(tmp_path, capsys):
    path = tmp_path / "flipped.mcap"
    path.write_bytes(_flipped(GOLDEN.read_bytes(), 20, seed=3, start=0.3))
    log = read_log(path)
    assert log.corrupt and "CRC" in log.error
    assert 0 < log.ticks < read_log(GOLDEN).ticks
    assert np.isfinite(log.particle_xy).all() and np.isfinite(log.robot_xy).all()
    assert main(["replay", str(path), "--json"]) == 1
    err = capsys.readouterr().err
    assert f"is corrupt after t = {log.times[-1]:.1f} s" in err and "cut short" not in err


def test_a_cut_log_is_cut_short_not_corrupt(tmp_path):
    path = tmp_path / "cut.mcap"
    data = GOLDEN.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    log = read_log(path)
    assert not log.complete and not log.corrupt and log.ticks > 0


def test_a_damaged_length_inside_a_closed_file_is_corruption(tmp_path):
    with open(GOLDEN, "rb") as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[-1].chunk_start_offset
    data = bytearray(GOLDEN.read_bytes())
    assert data[chunk] == 0x06  # a chunk record: opcode, then its 8-byte length
    data[chunk + 3] ^= 0x08  # the last chunk's length grows by 2**19: it ends past the file
    path = tmp_path / "long.mcap"
    path.write_bytes(bytes(data))
    log = read_log(path)
    assert log.corrupt and "EndOfFile" in log.error


@pytest.mark.parametrize("seed", range(40))
def test_random_damage_never_gives_a_traceback_or_an_impossible_tick(tmp_path, seed):
    path = tmp_path / "damaged.mcap"
    path.write_bytes(_flipped(GOLDEN.read_bytes(), 1 + seed % 25, seed))
    try:
        log = read_log(path)
    except LogError:
        return
    assert first_invalid_tick(log.times, log.robot_xy, log.robot_vel, log.particle_xy) is None
    if log.ticks:
        log_summary(log)


def test_an_impossible_tick_ends_the_log_there():
    times = np.array([0.0, 0.1, 0.2, 0.2, 0.4])
    robots = np.zeros((5, 2, 2))
    assert first_invalid_tick(times, robots, robots, robots) == 3  # time stood still
    robots[1, 0, 0] = np.nan
    assert first_invalid_tick(times, robots, robots, robots) == 1
    assert first_invalid_tick(times[:0], robots[:0], robots[:0], robots[:0]) is None
