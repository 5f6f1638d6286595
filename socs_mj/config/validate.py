"""Validation of a raw scenario dict, section by section, per ../shared/docs/scenario-format.md:
whatever a file or an override gets wrong is refused before any simulation starts (the
sections placed in the arena are checked in placement)."""

from __future__ import annotations

from socs_mj.config import defaults
from socs_mj.config.limits import check_limits, is_plain_name
from socs_mj.config.placement import read_depot, read_goal, read_obstacle, read_particles
from socs_mj.config.reach import check_reachable
from socs_mj.config.reader import Table, type_name
from socs_mj.config.schema import (
    Arena,
    Flock,
    Goal,
    Particles,
    Robots,
    Scenario,
    Scoring,
    Sensors,
    Sim,
    Supervisor,
)
from socs_mj.core.text import shown_value


def _arena(t: Table, dims: int) -> Arena:
    """[arena]: one positive extent per dimension."""
    arena = Arena(size=t.vector("size", dims, gt=0))
    t.finish()
    return arena


def _sim(t: Table) -> Sim:
    """[sim]: the control period must be a whole number of physics steps."""
    control_hz = t.number("control_hz", Sim.control_hz, gt=0)
    timestep = t.number("timestep", defaults.timestep(control_hz), gt=0)
    steps = 1.0 / (control_hz * timestep)
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-6:
        t.fail(
            "control_hz",
            f"1 / (control_hz * timestep) = {steps:.6g} must be a whole "
            "number (>= 1) of physics steps",
        )
    supervisor_hz = t.number("supervisor_hz", Sim.supervisor_hz, gt=0)
    if supervisor_hz > control_hz:
        t.fail(
            "supervisor_hz", f"must be <= [sim] control_hz ({control_hz:g}), got {supervisor_hz:g}"
        )
    t.finish()
    return Sim(timestep=timestep, control_hz=control_hz, supervisor_hz=supervisor_hz)


def _sensors(t: Table) -> Sensors:
    """[robots.sensors]: particles are sensed closer than obstacles (R_part < R_obs)."""
    obstacle_range = t.number("obstacle_range", Sensors.obstacle_range, gt=0)
    particle_range = t.number("particle_range", Sensors.particle_range, gt=0)
    if particle_range >= obstacle_range:
        t.fail(
            "particle_range",
            f"must be < [robots.sensors] obstacle_range "
            f"({obstacle_range:g}), got {particle_range:g}",
        )
    rays = t.integer("rays", Sensors.rays, ge=3)
    t.finish()
    return Sensors(obstacle_range=obstacle_range, particle_range=particle_range, rays=rays)


def _robots(t: Table) -> Robots:
    """[robots]: `initial` is an integer in 1..count or "auto" (None)."""
    count = t.integer("count", ge=1)
    initial = t.value("initial", "auto")
    if initial == "auto":
        initial = None
    elif not isinstance(initial, int) or isinstance(initial, bool):
        t.fail("initial", f'must be an integer or "auto", not {type_name(initial)}')
    elif initial < 1:
        t.fail("initial", f"must be >= 1, got {initial}")
    elif initial > count:
        t.fail("initial", f"more initial robots ({initial}) than [robots] count ({count})")
    robots = Robots(
        count=count,
        initial=initial,
        radius=t.number("radius", Robots.radius, gt=0),
        max_speed=t.number("max_speed", Robots.max_speed, gt=0),
        mass=t.number("mass", Robots.mass, gt=0),
        sensors=_sensors(t.table("sensors")),
    )
    t.finish()
    return robots


def _flock(t: Table, robots: Robots, particles: Particles, dims: int) -> Flock:
    """[flock]: neighbour spacing wide enough for two robots, a feasible cruise speed;
    the spacing limits default to rules on the robots and particles (config.defaults)."""
    d_rmin = t.number("d_rmin", defaults.d_rmin(robots, particles, dims), gt=0)
    if d_rmin <= 2 * robots.radius:
        t.fail(
            "d_rmin",
            f"must be > 2 * [robots] radius = {2 * robots.radius:g} or "
            f"neighbouring robots collide, got {d_rmin:g}",
        )
    d_rmax = t.number("d_rmax", defaults.d_rmax(robots, particles, dims), gt=0)
    if d_rmax <= d_rmin:
        t.fail("d_rmax", f"must be > [flock] d_rmin ({d_rmin:g}), got {d_rmax:g}")
    arc_span_deg = t.number("arc_span_deg", Flock.arc_span_deg, ge=180, le=270)
    cruise_speed = t.number("cruise_speed", Flock.cruise_speed, gt=0)
    if cruise_speed > robots.max_speed:
        t.fail(
            "cruise_speed",
            f"must be <= [robots] max_speed ({robots.max_speed:g}), got {cruise_speed:g}",
        )
    flock = Flock(
        d_rmin=d_rmin,
        d_rmax=d_rmax,
        arc_span_deg=arc_span_deg,
        cruise_speed=cruise_speed,
        expansion=t.boolean("expansion", Flock.expansion),
        deformation=t.boolean("deformation", Flock.deformation),
        split=t.boolean("split", Flock.split),
    )
    t.finish()
    return flock


def _ratio(t: Table, key: str, default: tuple[float, float]) -> tuple[float, float]:
    """A membership pair [a, b] with 0 <= a < b."""
    a, b = t.vector(key, 2, default, ge=0)
    if a >= b:
        t.fail(key, f"must be [a, b] with a < b, got [{a:g}, {b:g}]")
    return a, b


def _supervisor(t: Table, arena: Arena, goal: Goal, flock: Flock) -> Supervisor:
    """[supervisor]: T_min <= T_max and the fuzzy parameters in range; T_min defaults to
    a rule on the arena and Q_min to "auto" (config.defaults)."""
    kind = t.string("kind", Supervisor.kind, choices=("fuzzy", "rules", "crisp"))
    alpha = t.number("alpha", Supervisor.alpha, ge=0, le=1)
    t_max = t.number("t_max", Supervisor.t_max, gt=0)
    t_min = t.number("t_min", defaults.t_min(t_max, arena, goal, flock.cruise_speed), ge=0)
    if t_min > t_max:
        t.fail("t_min", f"must be <= [supervisor] t_max ({t_max:g}), got {t_min:g}")
    supervisor = Supervisor(
        kind=kind,
        alpha=alpha,
        t_min=t_min,
        t_max=t_max,
        q_min=_q_min(t),
        d_ratio=_ratio(t, "d_ratio", Supervisor.d_ratio),
        q_ratio=_ratio(t, "q_ratio", Supervisor.q_ratio),
    )
    t.finish()
    return supervisor


def _q_min(t: Table) -> int | None:
    """An integer >= 0 or "auto" (None)."""
    if t.value("q_min", "auto") == "auto":
        return None
    return t.integer("q_min", ge=0)


def _scoring(t: Table) -> Scoring:
    """[scoring]: the late penalty cannot reward lateness."""
    scoring = Scoring(penalty_per_s=t.number("penalty_per_s", Scoring.penalty_per_s, ge=0))
    t.finish()
    return scoring


def build(raw: dict, source: str, text: str, overridden: frozenset[str]) -> Scenario:
    """Validate the raw TOML dict section by section; later sections see earlier ones."""
    top = Table(raw, source, "", "", overridden)
    name = top.string("name")
    if not is_plain_name(name):
        top.fail(
            "name",
            f"must be a plain word (letters, digits, _, -; up to 64), got {shown_value(name)}",
        )
    description = top.string("description", "")
    dims = top.integer("dims", 2)
    if dims not in (2, 3):
        top.fail("dims", f"must be 2 or 3, got {dims}")
    seed = top.integer("seed", 0, ge=0)
    arena = _arena(top.table("arena"), dims)
    sim = _sim(top.table("sim"))
    robots = _robots(top.table("robots"))
    obstacles = tuple(read_obstacle(t, dims, arena) for t in top.tables("obstacles"))
    depot = read_depot(top.table("depot"), dims, arena, robots, obstacles)
    goal = read_goal(top.table("goal"), dims, arena, obstacles)
    particles = read_particles(top.table("particles"), dims, arena, obstacles)
    flock = _flock(top.table("flock"), robots, particles, dims)
    scenario = Scenario(
        name=name,
        description=description,
        dims=dims,
        seed=seed,
        arena=arena,
        sim=sim,
        robots=robots,
        depot=depot,
        goal=goal,
        flock=flock,
        particles=particles,
        obstacles=obstacles,
        supervisor=_supervisor(top.table("supervisor"), arena, goal, flock),
        scoring=_scoring(top.table("scoring")),
        source=source,
        text=text,
    )
    top.finish()
    check_limits(scenario, top)
    check_reachable(scenario)
    return scenario
