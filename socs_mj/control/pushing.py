"""Pushing: particles that cannot outrun the flock (static, or slow) do not follow its
cage, so the cage must push them.

The flock tells from its own sensing: ParticleMemory.top_speed is the fastest the
particles were seen to move while no robot touched them. Below FOLLOW_SHARE of the
cruise speed they are pushed, not led. A formation that then carries particles

* closes its gaps well below a particle's width (PUSH_GAP_SHARE of it; tighter
  than D_Rmin if need be) and its neighbours repel each other only inside that gap,
  so its back holds the load instead of letting it slip through. Particles do not
  collide with one another, so a pushed load piles up against the back, and the
  pile presses the robots beside it apart: at 0.7 of a particle's width, the gap
  at the back of 10 robots pushing 39 particles opened to the whole width (0.12 m)
  and the pile went through (generated `static-12`);
* recruits no one (actions.expansion): a recruit's gap is a hole in the back;
* stops dodging its load: its robots hold their slots against the particles;
* slows to PUSH_SPEED_SHARE of the cruise speed;
* delivers with a flat blade: a pushed load rides just in front of the formation's
  back, so on a deep arc the robots' mean runs ahead of it and reaches the goal
  long before the load (control.delivery then allows only the time to cross it).
  Near the goal the arc flattens onto an ellipse only BLADE_DEPTH deep along the
  heading, at the same spacing, so its robots trail the load.

Pushing needs contacts between robots and particles: the planar arc has them, the
3D fish have none, so only a geometry that supports pushing builds it.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.geometry import arc
from socs_mj.control.geometry.base import FormationGeometry
from socs_mj.control.perception import ParticleMemory
from socs_mj.control.potential import FieldGains
from socs_mj.control.state import Formation
from socs_mj.core.vec import centroid, clamp

FOLLOW_SHARE = 0.5  # of cruise speed: particles seen slower than this are pushed, not led
PUSH_GAP_SHARE = 0.3  # of a particle's width: the widest gap between robots while pushing
PUSH_INFLUENCE = 0.8  # of the push gap: how far neighbours repel each other while pushing
PUSH_SPEED_SHARE = 0.6  # of cruise speed: how fast a formation pushes its load
BLADE_DEPTH = 0.1  # m: semi-axis along the heading of the blade that delivers a pushed load
RESHAPE_RATE = 0.2  # m/s: fastest change of a semi-axis while pushing
RESHAPE_SPEED_SHARE = 0.3  # of the pushing speed, while the blade is not yet flat
SPAN_STEP = 0.2  # rad/s: a pushing formation's span returns to the configured one
MIN_WATCHED = 10  # ticks of particles near robots seen before judging their speed


def left_behind(memory: ParticleMemory, cruise_speed: float) -> bool:
    """The particles met so far cannot outrun the flock (watched long enough): a cage
    leads none of them, and none it leaves behind goes anywhere."""
    watched = memory.watched >= MIN_WATCHED
    return watched and memory.top_speed < FOLLOW_SHARE * cruise_speed


@functools.lru_cache(maxsize=16)
def _push_gains(gains: FieldGains, influence: float) -> FieldGains:
    """`gains` with the robots' influence cut to `influence` (cached: asked every
    control tick of a push, and the kernels' gains are cached per FieldGains)."""
    return replace(gains, robot_influence=min(gains.robot_influence, influence))


class Pushing:
    """Decides whether the flock pushes its load, and shapes a pushing formation."""

    def __init__(self, scenario: Scenario, geometry: FormationGeometry, memory: ParticleMemory):
        self.geometry = geometry
        self.memory = memory
        self.cruise_speed = scenario.flock.cruise_speed
        gap = PUSH_GAP_SHARE * 2 * scenario.particles.radius
        self.spacing = 2 * scenario.robots.radius + gap
        self.influence = PUSH_INFLUENCE * gap

    def pushes(self, flock: Formation) -> bool:
        """A formation pushes when it carries particles that do not follow it (asked a
        few times a control tick)."""
        return flock.collected > 0 and left_behind(self.memory, self.cruise_speed)

    def gains(self, gains: FieldGains) -> FieldGains:
        """Fields in which neighbours repel only inside the push gap: their usual
        repulsion would hold them apart wider than a particle."""
        return _push_gains(gains, self.influence)

    def speed_share(self, flock: Formation, delivering: bool) -> float:
        """Slow while pushing, slower while the blade is still flattening."""
        flattening = delivering and flock.along > 1.5 * BLADE_DEPTH
        return PUSH_SPEED_SHARE * (RESHAPE_SPEED_SHARE if flattening else 1.0)

    def aim(self, flock: Formation, goal: np.ndarray) -> np.ndarray:
        """Where the centre aims to put its robots' mean on the goal (unloading starts
        when that mean enters it), not the centre itself, which leads the robots of a
        blade."""
        if flock.slots is None:
            return goal
        return goal + (flock.centre - centroid(flock.slots))

    def reshape(self, flock: Formation, delivering: bool, dt: float) -> None:
        """A tight circle, or (delivering) a flat blade: `along` moves toward its
        target and `across` follows, so neighbours stay the push spacing apart."""
        n, span = flock.size, self.geometry.span
        circle = arc.arc_radius(n, self.spacing, span)
        target = BLADE_DEPTH if delivering else circle
        step = RESHAPE_RATE * dt
        flock.along = clamp(target, flock.along - step, flock.along + step)
        flock.radius = arc.across_for_spacing(n, round(flock.along, 3), self.spacing, span)
        flock.span = clamp(span, flock.span - SPAN_STEP * dt, flock.span + SPAN_STEP * dt)
