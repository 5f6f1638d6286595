"""Controller defaults derived from the scenario, for the keys a file leaves out.

A workspace that sets only its geometry, robots and particles should work as well as
a tuned one. These rules give, on paper_fig8's workspace, the values it was tuned
to by hand, and carry them over to other robots, particles and arenas:

* `[flock] d_rmin` = 8/3 r: neighbours keep a third of a robot radius r between
  their surfaces (0.4 m for r = 0.15 m).
* `[flock] d_rmax` = 2 r + 4 S_p: the widest gap between neighbours is four
  particle safety radii S_p (0.9 m for the defaults), and at least d_rmin + 2 r.
* In 3D a net holds fish by their fleeing alone (they have no contacts), so its
  mesh follows the flee radius F: `d_rmin` = F and `d_rmax` = 7/4 F, which keeps
  every hole narrower than the 2 F a fish can slip through unchased (0.8 m and
  1.4 m for the defaults, the values fishnet_3d was tuned to); never tighter than
  the planar rules.
* `[supervisor] t_min` = T_max - TIME_MIN_CROSSINGS L / v, at least 0: the clock
  starts to weigh when TIME_MIN_CROSSINGS trips home remain, L being the longest
  straight way home (the farthest arena corner from the goal) and v the cruise
  speed (169 s for paper_fig8, which was tuned to 170 s).
* `[supervisor] q_min` = "auto": three quarters of what all N robots cage at their
  widest, C(N), and no more than there are particles; the controller resolves it,
  since C(n) is the formation's geometry (socs_mj.control.geometry).

* `[sim] timestep` = the longest step of at most MAX_TIMESTEP_S that divides the
  control period whole (0.01 s at the default 5 Hz), so that any control rate
  works, not only those whose period is a whole number of 0.01 s steps; halving it
  changes what paper_fig8 and fishnet_3d deliver no more than the seed does
  (tests/test_physics_options.py), and a shorter step only slows every run.

The rates (`[sim] control_hz` 5, `supervisor_hz` 1) and `[supervisor] alpha` (0.3)
are plain defaults in socs_mj.config.schema.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from socs_mj.config.schema import Arena, Goal, Particles, Robots

MIN_SPACING_PER_RADIUS = 8.0 / 3.0  # d_rmin over the robot radius
MAX_GAP_PER_SAFETY_RADIUS = 4.0  # (d_rmax - 2 r) over the particle safety radius
TIME_MIN_CROSSINGS = 2.75  # trips home left when the clock starts to weigh
NET_MESH_PER_FLEE_RADIUS = 1.75  # d_rmax of a 3D net over the fish's flee radius
AUTO_Q_MIN_SHARE = 0.75  # of min(C(N), particles): Q_min when it is "auto"


MAX_TIMESTEP_S = 0.01  # the longest default physics step (tests/test_physics_options.py)
DIGITS = 9  # derived lengths are rounded, so 8/3 * 0.15 reads 0.4


def timestep(control_hz: float) -> float:
    """The default physics step: as long as the results allow, a whole number per tick."""
    period = 1.0 / control_hz
    return period / math.ceil(period / MAX_TIMESTEP_S - 1e-9)


def d_rmin(robots: Robots, particles: Particles, dims: int) -> float:
    spacing = MIN_SPACING_PER_RADIUS * robots.radius
    if dims == 3:
        spacing = max(spacing, particles.flee_radius)
    return round(spacing, DIGITS)


def d_rmax(robots: Robots, particles: Particles, dims: int) -> float:
    spacing = 2.0 * robots.radius + MAX_GAP_PER_SAFETY_RADIUS * particles.safety_radius
    if dims == 3:
        spacing = max(spacing, NET_MESH_PER_FLEE_RADIUS * particles.flee_radius)
    return round(max(spacing, d_rmin(robots, particles, dims) + 2.0 * robots.radius), DIGITS)


def longest_way_home(arena: Arena, goal: Goal) -> float:
    """The farthest arena corner's straight distance from the goal's centre."""
    corners = np.array(list(itertools.product(*[(0.0, s) for s in arena.size])))
    return float(np.linalg.norm(corners - np.asarray(goal.center), axis=1).max())


def t_min(t_max: float, arena: Arena, goal: Goal, cruise_speed: float) -> float:
    crossing = longest_way_home(arena, goal) / cruise_speed
    return round(max(0.0, t_max - TIME_MIN_CROSSINGS * crossing), DIGITS)


def auto_q_min(capacity_all: int, particles_total: int) -> int:
    """Q_min for "auto", from C(N) of all robots and the particles there are."""
    return int(AUTO_Q_MIN_SHARE * min(capacity_all, particles_total))
