"""Offscreen video of a logged run: the MuJoCo world rebuilt from the log, state set per tick.

Each video frame shows two views side by side: the arena's `top` camera and a chase
camera that follows the flock's centre along its heading. Rendering uses EGL
(MuJoCo's offscreen context, `MUJOCO_GL=egl` or not) with shadows, reflections,
the skybox and multisampling off, which runs well above 30 frames/s on llvmpipe.
Robot and particle geoms have alpha 0 in the simulation model (so rangefinders
ignore them); the render model makes them opaque, flock members blue and idle
robots grey. Frames are encoded to H.264 MP4 by the ffmpeg that imageio-ffmpeg ships.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import mujoco
import numpy as np

from socs_mj.io.log import RunLog
from socs_mj.sim.physics import SocsPhysics

MEMBER_RGBA = (0.12, 0.42, 0.9, 1.0)
IDLE_RGBA = (0.55, 0.55, 0.6, 1.0)
PARTICLE_RGBA = (0.95, 0.55, 0.1, 1.0)
GOAL_RGBA = np.array([0.58, 0.0, 0.83, 0.9], dtype=np.float32)


class RenderUnavailable(RuntimeError):
    """No offscreen OpenGL (EGL) context could be made on this machine."""


def gl_context(width: int, height: int):
    """A current EGL context, whatever MUJOCO_GL said when MuJoCo was imported."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    try:
        from mujoco.egl import GLContext

        context = GLContext(width, height)
        context.make_current()
    except Exception as err:  # noqa: BLE001 - any failure means no EGL here
        why = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise RenderUnavailable(
            f"no EGL offscreen context ({why}); on Debian install libegl1 libegl-mesa0 "
            "libgl1-mesa-dri libgbm1"
        ) from None
    return context


def top_camera(model, scenario) -> mujoco.MjvCamera:
    """A straight-down camera that fits the arena (and its walls) into a square view."""
    sx, sy = scenario.arena.size[:2]
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (sx / 2, sy / 2, 0.0)
    camera.elevation, camera.azimuth = -90.0, 90.0
    half = 0.54 * max(sx, sy)
    camera.distance = half / math.tan(math.radians(model.vis.global_.fovy / 2))
    return camera


class FrameRenderer:
    """Renders the logged state of one tick from the top and chase cameras."""

    def __init__(self, log: RunLog, width: int = 640, height: int = 480):
        scenario = log.scenario()
        self.physics = SocsPhysics.from_scenario(scenario)
        self.model, self.data = self.physics.model.ptr, self.physics.data.ptr
        self.n, self.dims = scenario.robots.count, scenario.dims
        self.width, self.height = width, height
        model = self.model
        model.vis.quality.offsamples = 0
        model.vis.quality.numslices, model.vis.quality.numstacks = 12, 8  # small spheres
        floor = model.geom("floor").id
        model.geom_matid[floor] = -1  # a plain floor: texturing costs llvmpipe a third
        model.geom_rgba[floor] = (0.9, 0.9, 0.87, 1.0)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        names = [model.geom(i).name for i in range(model.ngeom)]
        self.robot_geoms = np.array(
            [i for i, name in enumerate(names) if name.startswith("robot") and "/" in name]
        )
        particle_geoms = [i for i, name in enumerate(names) if name.startswith("particle")]
        model.geom_rgba[particle_geoms] = PARTICLE_RGBA
        model.geom_rgba[self.robot_geoms] = IDLE_RGBA
        if self.dims == 3:  # the ship's ball and the depot are alpha 0 for the rangefinders
            model.geom_rgba[model.geom("goal").id] = (0.2, 0.75, 0.3, 0.3)
            model.geom_rgba[model.geom("depot").id] = (0.3, 0.45, 0.85, 0.35)
            walls = [i for i, name in enumerate(names) if name.startswith("wall")]
            model.geom_rgba[walls, 3] = 0.15  # full-depth walls would hide the bay
        self.context = gl_context(width, height)
        self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.scene = mujoco.MjvScene(model, maxgeom=2 * model.ngeom + 64)
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX"):
            self.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        self.option = mujoco.MjvOption()
        self.option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self.option.sitegroup[:] = 0
        self.top = top_camera(model, scenario)
        self.chase = mujoco.MjvCamera()
        self.chase.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.chase.distance = 5.0
        self.chase.elevation = -35.0
        self._azimuth: float | None = None
        sx, sy = scenario.arena.size[:2]
        self.top_width = min(width, max(16, int(round(height * sx / sy / 16)) * 16))
        self.frame_size = (self.top_width + width, height)
        self.viewports = {
            "top": mujoco.MjrRect(0, 0, self.top_width, height),
            "chase": mujoco.MjrRect(0, 0, width, height),
        }
        self.pixels = {
            "top": np.zeros((height, self.top_width, 3), dtype=np.uint8),
            "chase": np.zeros((height, width, 3), dtype=np.uint8),
        }
        self._members: tuple | None = None
        self.log = log

    def set_tick(self, i: int) -> None:
        """Put the world in the logged state of tick i."""
        log, data = self.log, self.data
        split = self.dims * self.n
        data.qpos[:split] = log.robot_xy[i].ravel()
        data.qpos[split:] = log.particle_xy[i].ravel()
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)
        members = tuple(log.flock[i]["members"])
        if members != self._members:
            self._members = members
            self.model.geom_rgba[self.robot_geoms] = IDLE_RGBA
            self.model.geom_rgba[self.robot_geoms[list(members)]] = MEMBER_RGBA

    def render(self, i: int) -> np.ndarray:
        """(H, W_top + W, 3) uint8 frame of tick i: top view left, chase view right."""
        self.set_tick(i)
        flock = self.log.flock[i]
        heading = math.degrees(flock["heading"])
        if self._azimuth is None:
            self._azimuth = heading
        turn = (heading - self._azimuth + 180.0) % 360.0 - 180.0
        self._azimuth += 0.15 * turn  # smooth the chase camera's turns
        self.chase.azimuth = self._azimuth
        self.chase.lookat[:] = (*flock["centre"], 0.0)[:3]
        views = [self._view("top", self.top, flock), self._view("chase", self.chase, flock)]
        return np.concatenate(views, axis=1)

    def _view(self, name: str, camera, flock) -> np.ndarray:
        mujoco.mjv_updateScene(
            self.model,
            self.data,
            self.option,
            None,
            camera,
            mujoco.mjtCatBit.mjCAT_ALL,
            self.scene,
        )
        self._decorate(flock)
        viewport, pixels = self.viewports[name], self.pixels[name]
        mujoco.mjr_render(viewport, self.scene, self.mjr)
        mujoco.mjr_readPixels(pixels, None, viewport, self.mjr)
        return pixels[::-1]

    def _decorate(self, flock) -> None:
        """The temporary goal as a purple post and the slots as small dark spheres."""
        extras = []
        if flock.get("temporary_goal") is not None:
            goal = (*flock["temporary_goal"], 0.3)[:3]
            extras.append((mujoco.mjtGeom.mjGEOM_CYLINDER, (0.12, 0.12, 0.3), goal))
        for slot in flock.get("slots", []):
            position = (*slot, 0.02)[:3]
            extras.append((mujoco.mjtGeom.mjGEOM_SPHERE, (0.04, 0.04, 0.04), position))
        scene = self.scene
        eye = np.eye(3).ravel()
        for kind, size, pos in extras:
            if scene.ngeom >= scene.maxgeom:
                break
            geom = scene.geoms[scene.ngeom]
            rgba = GOAL_RGBA if kind == mujoco.mjtGeom.mjGEOM_CYLINDER else (0.1, 0.2, 0.6, 1)
            mujoco.mjv_initGeom(
                geom, kind, np.array(size), np.array(pos), eye, np.asarray(rgba, np.float32)
            )
            scene.ngeom += 1

    def close(self) -> None:
        self.mjr.free()
        self.context.free()


def render_video(
    log: RunLog, path: str | Path, fps: float = 30.0, width: int = 640, height: int = 480
) -> dict:
    """Write an MP4 with one frame per logged tick; returns frames, wall_s, frames_per_s."""
    import imageio_ffmpeg

    renderer = FrameRenderer(log, width, height)
    start = time.perf_counter()
    writer = imageio_ffmpeg.write_frames(
        str(path),
        renderer.frame_size,
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=16,
        output_params=["-preset", "ultrafast", "-crf", "26"],
    )
    writer.send(None)
    try:
        for i in range(log.ticks):
            writer.send(renderer.render(i))
    finally:
        writer.close()
        renderer.close()
    wall = time.perf_counter() - start
    return {"frames": log.ticks, "wall_s": wall, "frames_per_s": log.ticks / max(wall, 1e-9)}
