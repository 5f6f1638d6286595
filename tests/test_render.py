"""Offscreen rendering of a logged run: one frame that shows the scene, and a short MP4."""

from __future__ import annotations

import numpy as np
import pytest
from rendering import renderer_or_skip
from test_mcaplog import SMALL

from socs_mj.config import parse_scenario
from socs_mj.env.rollout import run_episode
from socs_mj.io.log import LogWriter, read_log


@pytest.fixture(scope="module")
def renderer(tmp_path_factory):
    from socs_mj.io.render import FrameRenderer

    path = tmp_path_factory.mktemp("render") / "run.mcap"
    scenario = parse_scenario(
        SMALL, "small.toml", {"supervisor.t_min": 4.0, "supervisor.t_max": 8.0}
    )
    run_episode(scenario, 0, observer=LogWriter(path, scenario, 0))
    log = read_log(path)
    frames = renderer_or_skip(lambda: FrameRenderer(log, width=320, height=240))
    yield frames
    frames.close()


def test_rendered_frame_shows_the_scene(renderer):
    frame = renderer.render(renderer.log.ticks - 1)
    assert frame.shape == (240, renderer.top_width + 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not blank
    top = frame[:, : renderer.top_width].reshape(-1, 3).astype(int)
    r, g, b = top.T
    assert np.count_nonzero((b > 150) & (r < 100)) > 5  # blue robots are drawn (alpha restored)
    assert np.count_nonzero((r > 200) & (g > 100) & (g < 180) & (b < 80)) > 2  # orange particles


def test_video_is_an_mp4_with_one_frame_per_tick(renderer, tmp_path):
    from socs_mj.io.render import render_video

    path = tmp_path / "run.mp4"
    stats = render_video(renderer.log, path, width=320, height=240)
    assert stats["frames"] == renderer.log.ticks
    head = path.read_bytes()[:12]
    assert head[4:8] == b"ftyp"
