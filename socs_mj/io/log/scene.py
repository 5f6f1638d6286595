"""Foxglove scene markup of a run: the static scene (2D or the 3D water) and the flock's."""

from __future__ import annotations

import math

import numpy as np
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from socs_mj.config import Scenario
from socs_mj.core.geometry import convex_decomposition
from socs_mj.io.log.schema import FRAME, rgba, set_stamp
from socs_mj.sim.scene import OBSTACLE_HEIGHT

ROBOT_Z = 0.15


# ----------------------------------------------------------------- static scene
def static_scene(scenario: Scenario, ns: int) -> SceneUpdate:
    """Obstacles (prisms), arena walls, goal and depot, kept for the whole run."""
    if scenario.dims == 3:
        return water_scene(scenario, ns)
    update = SceneUpdate()
    sx, sy = scenario.arena.size[:2]
    walls = _entity(update, ns, "arena")
    loop = walls.lines.add(type=2, thickness=0.1, scale_invariant=False)  # LINE_LOOP
    loop.pose.orientation.w = 1.0
    loop.color.CopyFrom(rgba(0.45, 0.45, 0.5))
    for x, y in ((0, 0), (sx, 0), (sx, sy), (0, sy)):
        loop.points.add(x=x, y=y, z=0.05)
    floor = walls.cubes.add()
    _solid(floor, (sx / 2, sy / 2, -0.01), (sx, sy, 0.01), rgba(0.9, 0.9, 0.87))
    prisms = ((obstacle.polygon, OBSTACLE_HEIGHT, 0.0) for obstacle in scenario.obstacles)
    _obstacles(update, ns, prisms)
    _goal_and_depot(update, ns, scenario, flat=True)
    return update


def water_scene(scenario: Scenario, ns: int) -> SceneUpdate:
    """The 3D scene: the arena's box (seabed, translucent surface, edges), the rock
    prisms with their z extents, the ship's ball and the depot's box."""
    update = SceneUpdate()
    sx, sy, sz = scenario.arena.size
    arena = _entity(update, ns, "arena")
    for z, color in ((-0.01, rgba(0.76, 0.7, 0.55)), (sz, rgba(0.35, 0.6, 0.85, 0.15))):
        _solid(arena.cubes.add(), (sx / 2, sy / 2, z), (sx, sy, 0.01), color)
    edges = arena.lines.add(type=1, thickness=0.05, scale_invariant=False)  # LINE_LIST
    edges.pose.orientation.w = 1.0
    edges.color.CopyFrom(rgba(0.45, 0.45, 0.5))
    corners = [(0, 0), (sx, 0), (sx, sy), (0, sy)]
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1], strict=True):
        for z in (0.0, sz):
            edges.points.add(x=x0, y=y0, z=z)
            edges.points.add(x=x1, y=y1, z=z)
        edges.points.add(x=x0, y=y0, z=0.0)
        edges.points.add(x=x0, y=y0, z=sz)
    prisms = ((obstacle.polygon, obstacle.z[1], obstacle.z[0]) for obstacle in scenario.obstacles)
    _obstacles(update, ns, prisms)
    _goal_and_depot(update, ns, scenario, flat=False)
    return update


def _entity(update: SceneUpdate, ns: int, name: str) -> SceneEntity:
    """A named entity of `update` in the world frame, stamped `ns`."""
    entity = update.entities.add(frame_id=FRAME, id=name)
    set_stamp(entity.timestamp, ns)
    return entity


def _solid(primitive, centre, size, color) -> None:
    """Place, size and colour a cube, sphere or cylinder, upright (identity orientation)."""
    x, y, z = centre
    position = primitive.pose.position
    position.x, position.y, position.z = float(x), float(y), float(z)
    primitive.pose.orientation.w = 1.0
    primitive.size.x, primitive.size.y, primitive.size.z = size
    primitive.color.CopyFrom(color)


def _obstacles(update: SceneUpdate, ns: int, prisms) -> None:
    """All obstacles as one triangle list; `prisms` gives (polygon, top, bottom) each."""
    tris = _entity(update, ns, "obstacles").triangles.add()
    tris.pose.orientation.w = 1.0
    tris.color.CopyFrom(rgba(0.3, 0.32, 0.38))
    for polygon, top, bottom in prisms:
        _prism(tris, polygon, top, bottom)


def _goal_and_depot(update: SceneUpdate, ns: int, scenario: Scenario, flat: bool) -> None:
    """The goal and the depot: in 2D (`flat`) a disc and a box on the floor, in 3D the
    ship's ball and the depot's full box."""
    goal, depot = scenario.goal, scenario.depot
    d = 2 * goal.radius
    if flat:
        disc = _entity(update, ns, "goal").cylinders.add(bottom_scale=1.0, top_scale=1.0)
        _solid(disc, (*goal.center[:2], 0.005), (d, d, 0.01), rgba(0.2, 0.75, 0.3, 0.45))
        box_centre, box_size = (*depot.center[:2], 0.005), (*depot.size[:2], 0.01)
    else:
        ball = _entity(update, ns, "goal").spheres.add()
        _solid(ball, goal.center, (d, d, d), rgba(0.2, 0.75, 0.3, 0.3))
        box_centre, box_size = depot.center, depot.size
    box = _entity(update, ns, "depot").cubes.add()
    _solid(box, box_centre, box_size, rgba(0.3, 0.45, 0.85, 0.35))


def _prism(tris, polygon, height: float, bottom: float = 0.0) -> None:
    """Side walls and top face of an extruded polygon, as a triangle list."""
    poly = np.asarray(polygon, dtype=float)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        for x, y, z in (
            (a[0], a[1], bottom),
            (b[0], b[1], bottom),
            (b[0], b[1], height),
            (a[0], a[1], bottom),
            (b[0], b[1], height),
            (a[0], a[1], height),
        ):
            tris.points.add(x=x, y=y, z=z)
    for piece in convex_decomposition(polygon):
        for i in range(1, len(piece) - 1):
            for x, y in (piece[0], piece[i], piece[i + 1]):
                tris.points.add(x=float(x), y=float(y), z=height)


# ------------------------------------------------------------------ flock scene
class FlockScene:
    """The per-tick SceneUpdate: robots (flock members blue, idle grey), the arc through
    its slots, the heading arrow and the temporary goal.

    One message is built once and only its moving parts are rewritten each tick.
    """

    MEMBER = (0.12, 0.42, 0.9, 1.0)
    IDLE = (0.55, 0.55, 0.6, 1.0)

    def __init__(self, robots: int, robot_radius: float, dims: int = 2):
        self.dims = dims
        self.update = SceneUpdate()
        self.robots = _entity(self.update, 0, "robots")
        d = 2 * robot_radius
        self.spheres = []
        for _ in range(robots):
            sphere = self.robots.spheres.add()
            sphere.pose.orientation.w = 1.0
            sphere.size.x = sphere.size.y = sphere.size.z = d
            self.spheres.append(sphere)
        self.member = None
        self.formation = _entity(self.update, 0, "formation")
        self.strips = []  # one LINE_STRIP per formation (two while the flock is split)
        self.arrow = self.formation.arrows.add(
            shaft_length=0.5, shaft_diameter=0.05, head_length=0.2, head_diameter=0.15
        )
        self.arrow.color.CopyFrom(rgba(0.1, 0.2, 0.6))
        self.goal = _entity(self.update, 0, "temporary_goal")
        self.marker = None

    def message(self, flock: dict, slots, robot_xy: np.ndarray, ns: int) -> bytes:
        """The serialized SceneUpdate for one tick, from its /flock fields and slots."""
        for entity in (self.robots, self.formation, self.goal):
            set_stamp(entity.timestamp, ns)
        self._robots(robot_xy, tuple(flock["members"]))
        self._arcs(np.asarray(slots, dtype=float), flock.get("groups") or [flock["members"]])
        pose = self.arrow.pose
        pose.position.x, pose.position.y, pose.position.z = (*flock["centre"], 0.05)[:3]
        _orient_arrow(pose.orientation, flock)
        self._goal(flock["temporary_goal"])
        return self.update.SerializeToString()

    def _robots(self, robot_xy: np.ndarray, members: tuple) -> None:
        """Move the spheres; recolour them only when the membership changed."""
        for sphere, (x, y, *z) in zip(self.spheres, robot_xy.tolist(), strict=True):
            position = sphere.pose.position
            position.x, position.y, position.z = x, y, z[0] if z else ROBOT_Z
        if members != self.member:
            self.member = members
            inside = set(members)
            for index, sphere in enumerate(self.spheres):
                c = sphere.color
                c.r, c.g, c.b, c.a = self.MEMBER if index in inside else self.IDLE

    def _arcs(self, slots: np.ndarray, groups: list) -> None:
        """Each formation's arc through its own slots (slots come group after group)."""
        if len(self.strips) != len(groups):
            del self.formation.lines[:]
            self.strips = []
            for _ in groups:
                strip = self.formation.lines.add(type=0, thickness=0.04)  # LINE_STRIP
                strip.pose.orientation.w = 1.0
                strip.color.CopyFrom(rgba(0.1, 0.2, 0.6))
                self.strips.append(strip)
        start = 0
        for strip, group in zip(self.strips, groups, strict=True):
            xyz = slots[start : start + len(group)].tolist()
            start += len(group)
            points = strip.points
            if len(points) != len(xyz):
                del points[:]
                for _ in xyz:
                    points.add(z=0.05)
            for point, (x, y, *z) in zip(points, xyz, strict=True):
                point.x, point.y = x, y
                if z:
                    point.z = z[0]

    def _goal(self, goal) -> None:
        """The temporary goal's cylinder, added when one is set and dropped when none is."""
        if goal is None and self.marker is not None:
            del self.goal.cylinders[:]
            self.marker = None
        elif goal is not None:
            if self.marker is None:
                self.marker = self.goal.cylinders.add(bottom_scale=1.0, top_scale=1.0)
                self.marker.pose.orientation.w = 1.0
                self.marker.size.x = self.marker.size.y = 0.25
                self.marker.size.z = 0.6
                self.marker.color.CopyFrom(rgba(0.58, 0.0, 0.83, 0.9))
            position = self.marker.pose.position
            position.x, position.y, position.z = (*goal, 0.3)[:3]


def _orient_arrow(orientation, flock: dict) -> None:
    """The quaternion turning the arrow's x axis onto the heading (3D `forward` if given)."""
    fx, fy, fz = flock.get("forward") or (math.cos(flock["heading"]), math.sin(flock["heading"]), 0)
    # Half-way vector between x and the heading: q = (1 + fx, 0, -fz, fy), normalised.
    w, y, z = 1.0 + fx, -fz, fy
    norm = math.sqrt(w * w + y * y + z * z)
    if norm < 1e-9:  # straight back: half a turn about z
        orientation.x, orientation.y, orientation.z, orientation.w = 0.0, 0.0, 1.0, 0.0
        return
    orientation.x, orientation.y, orientation.z, orientation.w = 0.0, y / norm, z / norm, w / norm
