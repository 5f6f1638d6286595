"""Render tests skip where EGL is missing, except where SOCS_REQUIRE_RENDER=1 (CI sets
it): there a machine that cannot render fails the run instead of passing it quietly."""

from __future__ import annotations

import os

import pytest

from socs_mj.io.render import RenderUnavailable


def renderer_or_skip(make):
    """`make()`, a FrameRenderer; a skip (or, when rendering is required, a failure)
    if this machine has no offscreen OpenGL."""
    try:
        return make()
    except RenderUnavailable as err:
        if os.environ.get("SOCS_REQUIRE_RENDER") == "1":
            pytest.fail(f"SOCS_REQUIRE_RENDER=1 but rendering is unavailable: {err}")
        pytest.skip(f"EGL offscreen rendering is unavailable here: {err}")
