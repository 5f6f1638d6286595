"""Bounds on scenario values beyond consistency: what keeps one run within this machine's
memory and time, its physics resolvable, and its name safe to put in a file path.

A consistent scenario can still ask for 146 TiB of grid (a 1e12 m arena), a run that
never ends (a 1e-300 s physics step) or robots that cross an obstacle in one step;
`check_limits` refuses those before anything is built, naming the key as the file
writes it. `arena_bytes` sizes MuJoCo's memory for a scene (socs_mj.sim.scene), and
a scene that would not fit this machine is refused too.
"""

from __future__ import annotations

import os
import re

from socs_mj.config.reader import Table
from socs_mj.config.schema import Scenario
from socs_mj.core.text import number

NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
"""A scenario name: one plain word, safe as a file name (runs/<name>-<seed>/)."""

MAX_ARENA_M = 100.0  # per side: the particles' wall field is a 5 cm grid over the arena
MAX_RANGE_M = 200.0  # sensor ranges: the shared map samples every ray along its length
MAX_ROBOTS = 200
MAX_RAYS = 360
MAX_PARTICLES = 10_000
MAX_Q_MIN = 1_000_000
MIN_ROBOT_RADIUS_M = 0.02  # the depot grid has a slot every 2.5 radii
MIN_TIMESTEP_S = 1e-4
MAX_T_MAX_S = 100_000.0  # an episode may run to 2 T_max
MAX_STEPS_PER_CONTROL = 10_000
MAX_EPISODE_STEPS = 100_000_000  # physics steps in 2 T_max
MIN_PLANAR_FLOCK = 2  # the 2D arc spaces its robots over n - 1 gaps
ARENA_BASE_BYTES = 16 * 2**20  # the fixed arena every scene had: ample for the bundled tasks
PAIR_BUFFERS = 3  # ints per body pair on MuJoCo's stack: its broadphase's buffers, their sort
CONTACTS_PER_BODY = 4  # room for a particle pressed by robots against a wall, say
CONTACT_BYTES = 4096  # one contact: mjContact, its constraint rows, the solver's share


def arena_bytes(scenario: Scenario) -> int:
    """MuJoCo memory (`<size memory>`) a scene needs to compile and step.

    MuJoCo's collision broadphase takes two int buffers with room for every pair of
    bodies from its stack at every step, and may sort as many: quadratic in the bodies
    (17 MB at 40 robots and 2,000 particles), where the fixed 16 MB arena ran out.
    Contacts and their constraint rows come on top, a few per body.
    """
    bodies = 1 + scenario.robots.count + scenario.particles_total  # the world, then each
    pairs = bodies * (bodies - 1) // 2
    contacts = CONTACTS_PER_BODY * bodies
    return ARENA_BASE_BYTES + PAIR_BUFFERS * 4 * pairs + CONTACT_BYTES * contacts


def machine_bytes() -> int:
    """Memory available to a run on this machine (physical memory where /proc is not)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def is_plain_name(name: str) -> bool:
    """Whether `name` may become part of a file path as it is."""
    return NAME_RE.fullmatch(name) is not None


def check_limits(scenario: Scenario, top: Table) -> None:
    """Refuse the first value out of bounds; `top` is the file's top-level table."""
    _check_sizes(scenario, top)
    _check_time(scenario, top)
    _check_speeds(scenario, top)


def _check_sizes(scenario: Scenario, top: Table) -> None:
    """Extents and counts, which set the size of every grid and array of a run."""
    if max(scenario.arena.size) > MAX_ARENA_M:
        _at_most(top.table("arena"), "size", max(scenario.arena.size), MAX_ARENA_M, " m a side")
    robots = top.table("robots")
    _at_most(robots, "count", scenario.robots.count, MAX_ROBOTS)
    minimum = MIN_PLANAR_FLOCK if scenario.dims == 2 else 1
    for key, value in (("count", scenario.robots.count), ("initial", scenario.robots.initial)):
        if value is not None and value < minimum:
            robots.fail(key, f"a 2D flock needs at least {minimum} robots for its arc, got {value}")
    if scenario.robots.radius < MIN_ROBOT_RADIUS_M:
        robots.fail(
            "radius", f"must be >= {MIN_ROBOT_RADIUS_M:g} m, got {number(scenario.robots.radius)}"
        )
    sensors = robots.table("sensors")
    _at_most(sensors, "rays", scenario.robots.sensors.rays, MAX_RAYS)
    _at_most(sensors, "obstacle_range", scenario.robots.sensors.obstacle_range, MAX_RANGE_M, " m")
    particles = top.table("particles")
    for table, cluster in zip(
        particles.tables("clusters"), scenario.particles.clusters, strict=True
    ):
        _at_most(table, "count", cluster.count, MAX_PARTICLES)
    if scenario.particles_total > MAX_PARTICLES:
        particles.fail(
            "clusters",
            f"{scenario.particles_total} particles in all; at most {MAX_PARTICLES}",
        )
    if scenario.supervisor.q_min is not None:  # None is "auto"
        _at_most(top.table("supervisor"), "q_min", scenario.supervisor.q_min, MAX_Q_MIN)
    _check_memory(scenario, particles)


def _check_memory(scenario: Scenario, particles: Table) -> None:
    """A scene whose physics would not fit this machine's memory, in one line."""
    need, have = arena_bytes(scenario), machine_bytes()
    if need > have:
        particles.fail(
            "clusters",
            f"{scenario.particles_total} particles and {scenario.robots.count} robots need "
            f"{need / 2**20:.0f} MiB of MuJoCo memory; this machine has {have / 2**20:.0f} MiB "
            "available",
        )


def _check_time(scenario: Scenario, top: Table) -> None:
    """The physics step, the control period and the episode's length, so a run ends."""
    sim = scenario.sim
    if sim.timestep < MIN_TIMESTEP_S:
        top.table("sim").fail(
            "timestep", f"must be >= {MIN_TIMESTEP_S:g} s, got {number(sim.timestep)}"
        )
    if sim.steps_per_control > MAX_STEPS_PER_CONTROL:
        top.table("sim").fail(
            "control_hz",
            f"1 / (control_hz * timestep) = {sim.steps_per_control} physics steps per control "
            f"tick; at most {MAX_STEPS_PER_CONTROL}",
        )
    t_max = scenario.supervisor.t_max
    supervisor = top.table("supervisor")
    _at_most(supervisor, "t_max", t_max, MAX_T_MAX_S, " s")
    steps = 2 * t_max / sim.timestep
    if steps > MAX_EPISODE_STEPS:
        supervisor.fail(
            "t_max",
            f"an episode of 2 * t_max = {number(2 * t_max)} s takes {steps:.3g} physics steps "
            f"of {number(sim.timestep)} s; at most {MAX_EPISODE_STEPS:.0e}",
        )


def _check_speeds(scenario: Scenario, top: Table) -> None:
    """No robot or particle may move more than its radius in one physics step, or
    contacts are missed and bodies pass through each other and the obstacles."""
    dt = scenario.sim.timestep
    for section, params in (("robots", scenario.robots), ("particles", scenario.particles)):
        step = params.max_speed * dt
        if step > params.radius:
            top.table(section).fail(
                "max_speed",
                f"at {number(params.max_speed)} m/s a {section[:-1]} moves {step:.3g} m in one "
                f"physics step of {number(dt)} s, more than its radius {number(params.radius)} m; "
                f"at most {params.radius / dt:.3g} m/s",
            )


def _at_most(table: Table, key: str, value: float, limit: float, unit: str = "") -> None:
    """Refuse `value` above `limit` (`unit` follows the limit in the message)."""
    if value > limit:
        table.fail(key, f"must be at most {number(limit)}{unit}, got {number(value)}")
