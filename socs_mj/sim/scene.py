"""Scenario -> MJCF scene, built with dm_control.mjcf.

The arena model (models/arena.xml) is the root. The builder sizes the floor, walls
the arena, adds one static mesh prism per convex piece of every obstacle, draws the
goal and the depot as non-colliding markers below the rangefinders' plane, attaches
the robots (models/robot.xml, with one rangefinder per ray) and the particles
(models/particle.xml).

Order matters for speed: robots are attached first and particles second, so their
joints and the rangefinder outputs are contiguous blocks that socs_mj.sim.physics reads
as array views.
"""

from __future__ import annotations

import math

import numpy as np
from dm_control import mjcf

from socs_mj.config import Scenario
from socs_mj.config.limits import arena_bytes
from socs_mj.core.geometry import convex_decomposition
from socs_mj.core.rays import ray_directions
from socs_mj.core.resources import models_dir

OBSTACLE_HEIGHT = 0.6
WALL_THICKNESS = 0.2
MARKER_HEIGHT = 0.002
ROBOT_SPEED_GAIN = 15.0  # actuator kv per kg of robot: ~70 ms velocity time constant
PARTICLE_TIME_CONSTANT = 0.1  # s; joint damping = mass / tau
WATER_DRAG = 1.0  # N s/m per kg of robot, in 3D: linear drag on each slide joint
SURFACE_RGBA = (0.35, 0.6, 0.85, 0.12)
GOAL_RGB = (0.2, 0.75, 0.3)
DEPOT_RGB = (0.3, 0.45, 0.85)


AXES = "xyz"


def robot_rest_height(scenario: Scenario) -> float:
    """Height of robot centres (and of every rangefinder ray) in the planar task.

    In 3D the z joint carries the depth itself, so the bodies hang at z = 0.
    """
    return scenario.robots.radius if scenario.dims == 2 else 0.0


def arena_height(scenario: Scenario) -> float:
    """Height of walls and of the obstacle prisms that have no z extent (2D)."""
    return scenario.arena.size[2] if scenario.dims == 3 else OBSTACLE_HEIGHT


def scene_xml(scenario: Scenario) -> tuple[str, dict]:
    """The scene's MJCF text and assets: `build_model(scenario).to_xml_string()`, fast.

    dm_control's MJCF object model costs milliseconds per attached model, half a minute
    for 2,000 particles; every particle is the same but for its name, so one is built
    and its lines (its default classes, its body) repeated under each particle's name.
    """
    count = scenario.particles_total
    root = build_model(scenario, particles=min(count, 1))
    lines = root.to_xml_string().splitlines(keepends=True)
    for marker in ('<default class="particle0/">', 'name="particle0/">'):
        first, last = _element(lines, marker)
        block = "".join(lines[first:last])
        copies = [block.replace("particle0/", f"particle{j}/") for j in range(1, count)]
        lines[last:last] = copies
    return "".join(lines), root.get_assets()


def _element(lines: list[str], marker: str) -> tuple[int, int]:
    """The span of lines of the element whose opening line holds `marker` (empty if
    none does): up to its closing tag at the same indentation."""
    starts = [k for k, line in enumerate(lines) if marker in line]
    if not starts:
        return 0, 0
    first = starts[0]
    indent = lines[first][: len(lines[first]) - len(lines[first].lstrip())]
    last = next(k for k in range(first, len(lines)) if lines[k].startswith(indent + "</"))
    return first, last + 1


def build_model(scenario: Scenario, particles: int | None = None) -> mjcf.RootElement:
    """The MJCF scene of a scenario (particles start at the origin); `particles` limits
    how many of them it holds (all by default)."""
    root = mjcf.from_path(str(models_dir() / "arena.xml"))
    root.option.timestep = scenario.sim.timestep
    root.size.memory = f"{math.ceil(arena_bytes(scenario) / 2**20)}M"
    _size_floor(root, scenario)
    _add_walls(root, scenario)
    if scenario.dims == 3:
        _add_water(root, scenario)
    _add_obstacles(root, scenario)
    _add_markers(root, scenario)
    for index in range(scenario.robots.count):
        _attach_robot(root, scenario, index)
    for index in range(scenario.particles_total if particles is None else particles):
        _attach_particle(root, scenario, index)
    return root


def _size_floor(root: mjcf.RootElement, scenario: Scenario) -> None:
    sx, sy = scenario.arena.size[:2]
    floor = root.find("geom", "floor")
    floor.pos = [sx / 2, sy / 2, 0]
    floor.size = [sx / 2, sy / 2, 0.1]
    root.find("material", "floor").texrepeat = [sx / 2, sy / 2]
    top = root.find("camera", "top")
    top.pos = [sx / 2, sy / 2, 1.25 * max(sx, sy) / (2 * math.tan(math.radians(22.5)))]


def _add_walls(root: mjcf.RootElement, scenario: Scenario) -> None:
    sx, sy = scenario.arena.size[:2]
    t, h = WALL_THICKNESS, arena_height(scenario) / 2
    walls = {
        "wall_south": ([sx / 2, -t / 2, h], [sx / 2 + t, t / 2, h]),
        "wall_north": ([sx / 2, sy + t / 2, h], [sx / 2 + t, t / 2, h]),
        "wall_west": ([-t / 2, sy / 2, h], [t / 2, sy / 2 + t, h]),
        "wall_east": ([sx + t / 2, sy / 2, h], [t / 2, sy / 2 + t, h]),
    }
    for name, (pos, size) in walls.items():
        root.worldbody.add("geom", name=name, dclass="wall", pos=pos, size=size)


def _add_water(root: mjcf.RootElement, scenario: Scenario) -> None:
    """The seabed (the floor, made solid) and the surface: planes robots and fish hit.

    The surface is faintly visible so that the rangefinders see it (they skip
    geoms with alpha 0).
    """
    sx, sy, sz = scenario.arena.size
    floor = root.find("geom", "floor")
    floor.contype, floor.conaffinity = 1, 3
    root.worldbody.add(
        "geom",
        name="surface",
        type="plane",
        pos=[sx / 2, sy / 2, sz],
        zaxis=[0, 0, -1],
        size=[sx / 2, sy / 2, 0.1],
        rgba=SURFACE_RGBA,
        contype=1,
        conaffinity=3,
    )


def _add_obstacles(root: mjcf.RootElement, scenario: Scenario) -> None:
    for index, obstacle in enumerate(scenario.obstacles):
        bottom, top = obstacle.z or (0.0, OBSTACLE_HEIGHT)
        for piece_index, piece in enumerate(convex_decomposition(obstacle.polygon)):
            name = f"obstacle{index}_{piece_index}"
            vertices = np.concatenate(
                [
                    np.c_[piece, np.full(len(piece), bottom)],
                    np.c_[piece, np.full(len(piece), top)],
                ]
            )
            root.asset.add("mesh", name=name, vertex=vertices.ravel().tolist())
            root.worldbody.add("geom", name=name, dclass="obstacle", mesh=name)


def _add_markers(root: mjcf.RootElement, scenario: Scenario) -> None:
    if scenario.dims == 3:
        _add_volume_markers(root, scenario)
        return
    gx, gy = scenario.goal.center[:2]
    goal_size = [scenario.goal.radius, MARKER_HEIGHT]
    _marker(root, "goal", "cylinder", [gx, gy, MARKER_HEIGHT], goal_size, GOAL_RGB + (0.45,))
    dx, dy = scenario.depot.center[:2]
    sx, sy = scenario.depot.size[:2]
    depot_size = [sx / 2, sy / 2, MARKER_HEIGHT]
    _marker(root, "depot", "box", [dx, dy, MARKER_HEIGHT], depot_size, DEPOT_RGB + (0.35,))


def _add_volume_markers(root: mjcf.RootElement, scenario: Scenario) -> None:
    """The ship's ball and the depot's box, in the water: alpha 0 keeps them out of
    the rangefinders (socs_mj.io.render makes them visible)."""
    goal, depot = scenario.goal, scenario.depot
    _marker(root, "goal", "sphere", list(goal.center), [goal.radius], GOAL_RGB + (0,))
    depot_size = [s / 2 for s in depot.size]
    _marker(root, "depot", "box", list(depot.center), depot_size, DEPOT_RGB + (0,))


def _marker(root: mjcf.RootElement, name: str, kind: str, pos, size, rgba) -> None:
    """A non-colliding marker geom (the goal or the depot)."""
    root.worldbody.add(
        "geom", name=name, dclass="marker", type=kind, pos=pos, size=size, rgba=list(rgba)
    )


def _body(file: str, name: str, radius: float, mass: float) -> mjcf.RootElement:
    """A robot or particle model from models/, its spherical shell sized."""
    model = mjcf.from_path(str(models_dir() / file))
    model.model = name
    shell = model.find("geom", "shell")
    shell.size = [radius]
    shell.mass = mass
    return model


def _attach_robot(root: mjcf.RootElement, scenario: Scenario, index: int) -> None:
    robots = scenario.robots
    model = _body("robot.xml", f"robot{index}", robots.radius, robots.mass)
    base = model.find("body", "base")
    if scenario.dims == 3:
        _add_depth_axis(model, base, robots.mass)
    for name in ("vx", "vy", "vz")[: scenario.dims]:
        actuator = model.find("actuator", name)
        actuator.kv = ROBOT_SPEED_GAIN * robots.mass
        actuator.ctrlrange = [-robots.max_speed, robots.max_speed]
    for ray, direction in enumerate(ray_directions(robots.sensors.rays, scenario.dims)):
        site = base.add("site", name=f"ray{ray}", zaxis=[*direction.tolist(), 0.0][:3])
        model.sensor.add(
            "rangefinder", name=f"range{ray}", site=site, cutoff=robots.sensors.obstacle_range
        )
    frame = root.attach(model)
    frame.pos = [0, 0, robot_rest_height(scenario)]


def _add_depth_axis(model: mjcf.RootElement, base, mass: float) -> None:
    """A robot's z joint and thruster; water drag damps all three axes (neutral
    buoyancy: the scene has no gravity)."""
    base.add("joint", name="z", axis=[0, 0, 1])
    model.actuator.add("velocity", name="vz", joint="z")
    for name in AXES:
        model.find("joint", name).damping = WATER_DRAG * mass


def _make_fish(model: mjcf.RootElement, scenario: Scenario) -> None:
    """A particle in 3D: a z joint, and no contacts at all, which makes 100 fish cheap
    (socs_mj.sim.particles keeps them off robots and rocks by behaviour); joint limits
    hold them inside the seabed, the surface and the walls."""
    model.find("body", "base").add("joint", name="z", axis=[0, 0, 1])
    shell = model.find("geom", "shell")
    shell.contype, shell.conaffinity = 0, 0
    r = scenario.particles.radius
    for name, extent in zip(AXES, scenario.arena.size, strict=True):
        model.find("joint", name).range = [r, extent - r]


def _attach_particle(root: mjcf.RootElement, scenario: Scenario, index: int) -> None:
    particles = scenario.particles
    model = _body("particle.xml", f"particle{index}", particles.radius, particles.mass)
    if scenario.dims == 3:
        _make_fish(model, scenario)
    for name in AXES[: scenario.dims]:
        model.find("joint", name).damping = particles.mass / PARTICLE_TIME_CONSTANT
    frame = root.attach(model)
    frame.pos = [0, 0, robot_rest_height(scenario)]
