"""MCAP trajectory logs of SOCS runs: the writer (a run observer), the reader, crash salvage.

One log holds one episode and carries everything needed to look at it again or
re-run it: the scenario file as an attachment, the seed, any overrides, and the
package and MuJoCo versions as metadata. Every control tick (the state after
reset, then after each environment step) records:

- ``/robots``: foxglove.PointCloud with float64 x, y, vx, vy per robot (exact state);
- ``/particles``: foxglove.PointCloud with float64 x, y per particle (exact state);
- ``/scene/flock``: foxglove.SceneUpdate with the robots, the formation arc through its
  slots, the heading and the temporary goal (``/scene/static`` has the obstacles, walls,
  goal and depot once, at t = 0);
- ``/ranges``: foxglove.PointCloud of the rangefinder hits (float32 x, y);
- ``/flock``: JSON (schema FLOCK_SCHEMA): centre, heading, R_F, span, members, slots,
  behaviour, temporary goal, Q, D, D_C, FD, C(n), and the metrics inputs.

Map updates go to ``/map/updates`` (JSON: the obstacle cells new since the last tick)
and, at most every MAP_EVERY_S simulated seconds, to ``/map`` (PointCloud of all obstacle cells).
Events go to ``/events`` (foxglove.Log, for people) and ``/events/json`` (the same
events as data); the final summary to ``/summary``. Timestamps are simulated time
in nanoseconds from the epoch, all in the ``world`` frame.

The writer flushes (closes its chunk) every `flush_every_s` simulated seconds, so a
killed run leaves a file whose finished chunks `read_log` still reads; it then sets
`RunLog.complete` False. `salvage` rewrites such a file as a valid, indexed one.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.exceptions import InvalidMagic, McapError
from mcap.records import (
    Attachment,
    Channel,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from socs_mj.config import Scenario, parse_scenario
from socs_mj.core.geometry import convex_decomposition
from socs_mj.core.version import __version__
from socs_mj.sim.scene import OBSTACLE_HEIGHT

PROFILE = "socs_mj"
FORMAT = "socs_mj.log/1"
FRAME = "world"
SCENARIO_ATTACHMENT = "scenario.toml"
METADATA_NAME = "socs_mj"
ROBOT_Z = 0.15
MAP_EVERY_S = 2.0  # the whole obstacle map as a point cloud, at most this often

F32, F64 = PackedElementField.FLOAT32, PackedElementField.FLOAT64

_NUMBER = {"type": "number"}
_XY = {"type": "array", "items": _NUMBER, "minItems": 2, "maxItems": 3}  # (x, y[, z])
_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
    "required": ["sec", "nsec"],
}

FLOCK_SCHEMA = {
    "title": "socs_mj.FlockState",
    "description": "The flock's state after one control tick (Q, D, D_C, FD, C(n), ...)",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "t": _NUMBER,
        "behaviour": {"type": "string", "enum": ["exploration", "exploitation"]},
        "behaviour_code": {"type": "integer"},
        "formed": {"type": "boolean"},
        "centre": _XY,
        "heading": _NUMBER,
        "forward": _XY,
        "radius": _NUMBER,
        "span": _NUMBER,
        "members": {"type": "array", "items": {"type": "integer"}},
        "groups": {
            "description": "each formation's robots in arc order (two while split)",
            "type": "array",
            "items": {"type": "array", "items": {"type": "integer"}},
        },
        "along": {"description": "semi-axis on the heading (> radius: deformed)", **_NUMBER},
        "recruits": {"type": "array", "items": {"type": "integer"}},
        "transition": {"type": "boolean"},
        "slots": {"type": "array", "items": _XY},
        "temporary_goal": {"oneOf": [_XY, {"type": "null"}]},
        "temporary_goals": {"type": "integer"},
        "Q": {"type": "integer"},
        "D": _NUMBER,
        "D_C": _NUMBER,
        "FD": _NUMBER,
        "C": {"type": "integer"},
        "exploit_time": {"oneOf": [_NUMBER, {"type": "null"}]},
        "exploit_reason": {"type": "string"},
        "delivered": {"type": "integer"},
        "collected": {"type": "integer"},
        "max_penetration_m": _NUMBER,
        "warnings": {"type": "object", "additionalProperties": {"type": "integer"}},
    },
    "required": ["timestamp", "t", "behaviour", "centre", "members", "Q", "D", "D_C", "FD", "C"],
}
EVENT_SCHEMA = {
    "title": "socs_mj.Event",
    "description": "One event of the run: behaviour switch, temporary goal, collected, ...",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "t": _NUMBER,
        "kind": {"type": "string"},
        "data": {"type": "object"},
    },
    "required": ["timestamp", "t", "kind", "data"],
}
MAP_SCHEMA = {
    "title": "socs_mj.MapUpdate",
    "description": "Obstacle cells of the shared map that are new since the last tick",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "t": _NUMBER,
        "cell": _NUMBER,
        "cells": {
            "type": "array",
            "items": {
                "type": "array",
                "items": {"type": "integer"},
                "minItems": 2,
                "maxItems": 3,
            },
        },
    },
    "required": ["timestamp", "t", "cell", "cells"],
}
SUMMARY_SCHEMA = {
    "title": "socs_mj.Summary",
    "description": "The run's summary.json, written when the run ends",
    "type": "object",
    "properties": {"scenario": {"type": "string"}, "seed": {"type": "integer"}},
    "required": ["scenario", "seed"],
}

PROTO_TOPICS = {
    "/robots": PointCloud,
    "/particles": PointCloud,
    "/ranges": PointCloud,
    "/map": PointCloud,
    "/scene/static": SceneUpdate,
    "/scene/flock": SceneUpdate,
    "/events": Log,
}
JSON_TOPICS = {
    "/flock": FLOCK_SCHEMA,
    "/events/json": EVENT_SCHEMA,
    "/map/updates": MAP_SCHEMA,
    "/summary": SUMMARY_SCHEMA,
}


class LogError(Exception):
    """The file is not a readable socs_mj log; the message is one line."""


def _ns(time_s: float) -> int:
    return int(round(time_s * 1e9))


_ENCODE = json.JSONEncoder(separators=(",", ":"), check_circular=False).encode


def _set_stamp(stamp, ns: int) -> None:
    """Fill a google.protobuf.Timestamp (FromNanoseconds is several times slower)."""
    stamp.seconds, stamp.nanos = divmod(ns, 1_000_000_000)


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _fields(names: str, kind: int) -> list[PackedElementField]:
    size = 8 if kind == F64 else 4
    return [
        PackedElementField(name=name, offset=size * i, type=kind) for i, name in enumerate(names)
    ]


def _color(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=r, g=g, b=b, a=a)


# ------------------------------------------------------------------------ writer
class LogWriter:
    """Run observer that writes the MCAP log: `on_tick(task, physics)`, then `close(summary)`.

    It only reads the task's public state (controller state, slots, shared map, metrics)
    and the physics views; it never changes them.
    """

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario,
        seed: int,
        overrides: dict | None = None,
        flush_every_s: float = 5.0,
    ):
        self.path = Path(path)
        self.scenario = scenario
        self.seed = int(seed)
        self.flush_every_s = flush_every_s
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=f"socs_mj {__version__}")
        self._channels = self._register()
        self._writer.add_attachment(
            create_time=0,
            log_time=0,
            name=SCENARIO_ATTACHMENT,
            media_type="application/toml",
            data=scenario.text.encode("utf-8"),
        )
        self._writer.add_metadata(
            METADATA_NAME,
            {
                "format": FORMAT,
                "package_version": __version__,
                "mujoco_version": mujoco.__version__,
                "seed": str(self.seed),
                "scenario": scenario.name,
                "scenario_source": str(scenario.source),
                "overrides": json.dumps(overrides or {}, sort_keys=True, default=str),
                "robots": str(scenario.robots.count),
                "particles": str(scenario.particles_total),
                "control_hz": repr(float(scenario.sim.control_hz)),
                "dims": str(scenario.dims),
            },
        )
        self._last_flush = 0.0
        self._last_map_publish = -math.inf
        self._map_seen: np.ndarray | None = None
        self._map_version = -1
        self._map_dirty = False
        self._events_seen = 0
        self._closed = False
        self._warning_total = 0
        self._warning_counts: dict[str, int] = {}
        self.dims = d = scenario.dims
        axes = ("x", "y", "z")[:d]
        self._robot_fields = _fields(axes + tuple(f"v{a}" for a in axes), F64)
        self._particle_fields = _fields(axes, F64)
        self._hit_fields = _fields(axes, F32)
        self._directions: np.ndarray | None = None
        self._written = 0
        self._clouds: dict[int, PointCloud] = {}
        self._map_points: list[np.ndarray] = []
        self._scene = FlockScene(scenario.robots.count, scenario.robots.radius, d)
        self._writer.flush()

    def _register(self) -> dict[str, int]:
        channels = {}
        for topic, cls in PROTO_TOPICS.items():
            schema = self._writer.register_schema(
                name=cls.DESCRIPTOR.full_name,
                encoding="protobuf",
                data=build_file_descriptor_set(cls).SerializeToString(),
            )
            channels[topic] = self._writer.register_channel(topic, "protobuf", schema)
        for topic, body in JSON_TOPICS.items():
            schema = self._writer.register_schema(
                name=body["title"], encoding="jsonschema", data=json.dumps(body).encode()
            )
            channels[topic] = self._writer.register_channel(topic, "json", schema)
        return channels

    def _put(self, topic: str, ns: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], ns, data, ns)

    def _put_json(self, topic: str, ns: int, body: dict) -> None:
        body["timestamp"] = _stamp(ns)
        self._put(topic, ns, _ENCODE(body).encode())

    def _cloud(self, ns: int, fields, stride: int, data: bytes) -> bytes:
        """A serialized PointCloud; one message per layout is kept and refilled."""
        cloud = self._clouds.get(stride)  # each layout has its own stride
        if cloud is None:
            cloud = PointCloud(frame_id=FRAME, point_stride=stride, fields=fields)
            cloud.pose.orientation.w = 1.0
            self._clouds[stride] = cloud
        _set_stamp(cloud.timestamp, ns)
        cloud.data = data
        return cloud.SerializeToString()

    # ------------------------------------------------------------- per tick
    def on_tick(self, task, physics) -> None:
        """Record the state after one control tick (call after reset and after each step).

        (A writer thread fed with these snapshots measured slower: the GIL handovers
        with the run's own Python cost more than the encoding saves.)
        """
        self._write(self._snapshot(task, physics))

    def _snapshot(self, task, physics) -> tuple:
        t = float(physics.time())
        state, controller, metrics = task.controller.state, task.controller, task.metrics
        if self._directions is None:
            self._directions = np.array(controller.ray_directions, dtype=float)
        robots = np.concatenate([physics.robot_qpos, physics.robot_qvel], axis=1)
        cells = self._new_cells(controller.map)
        snapshot = (
            t,
            robots,
            physics.particle_qpos.copy(),
            physics.range_data.copy(),
            np.array(controller.slots, dtype=float),
            self._flock(t, state, metrics, physics),
            cells,
            controller.map.cell,
            self._new_events(task.events),
        )
        return snapshot

    def _write(self, snapshot: tuple) -> None:
        """Encode and write one tick's messages; flush every flush_every_s."""
        t, robots, particles, ranges, slots, flock, cells, cell, events = snapshot
        ns = _ns(t)
        if not self._written:
            self._put("/scene/static", ns, static_scene(self.scenario, ns).SerializeToString())
        self._written += 1
        d = self.dims
        xy = robots[:, :d]
        self._put("/robots", ns, self._cloud(ns, self._robot_fields, 16 * d, robots.tobytes()))
        cloud = self._cloud(ns, self._particle_fields, 8 * d, particles.tobytes())
        self._put("/particles", ns, cloud)
        self._put("/ranges", ns, self._cloud(ns, self._hit_fields, 4 * d, self._hits(xy, ranges)))
        self._put("/scene/flock", ns, self._scene.message(flock, slots, xy, ns))
        flock["slots"] = np.round(slots, 4).tolist()
        self._put_json("/flock", ns, flock)
        self._map(t, ns, cells, cell)
        for event in events:
            self._event(_ns(event.time_s), event.time_s, event.kind, event.data)
        if t - self._last_flush >= self.flush_every_s - 1e-9:
            self._writer.flush()
            self._last_flush = t

    def _hits(self, xy: np.ndarray, ranges: np.ndarray) -> bytes:
        robot, ray = np.nonzero(ranges >= 0.0)
        if not len(robot):
            return b""
        points = xy[robot] + self._directions[ray] * ranges[robot, ray][:, None]
        return points.astype(np.float32).tobytes()

    def _flock(self, t, state, metrics, physics) -> dict:
        goal = state.temporary_goal
        return {
            "t": t,
            "behaviour": state.behaviour.name.lower(),
            "behaviour_code": int(state.behaviour),
            "formed": bool(state.formed),
            "centre": np.asarray(state.centre, dtype=float).tolist(),
            "heading": float(state.heading),
            **self._forward(state),
            "radius": float(state.radius),
            "span": float(state.span),
            "members": np.asarray(state.members).tolist(),
            "groups": [np.asarray(group).tolist() for group in state.groups],
            "along": float(state.along),
            "recruits": [int(robot) for robot in state.recruits],
            "transition": bool(state.transition),
            "temporary_goal": None
            if goal is None
            else np.asarray(goal.position, dtype=float).tolist(),
            "temporary_goals": len(state.temporary_goals),
            "Q": int(state.collected),
            "D": float(state.distance_to_goal),
            "D_C": float(state.critical_distance),
            "FD": float(state.fd),
            "C": int(state.capacity),
            "exploit_time": state.exploit_time,
            "exploit_reason": state.exploit_reason,
            "delivered": int(metrics.delivered),
            "collected": int(np.count_nonzero(metrics.ever_collected)),
            "max_penetration_m": float(metrics.max_penetration_m),
            "warnings": self._warnings(physics),
        }

    def _forward(self, state) -> dict:
        """The net's 3D heading, in 3D only (the yaw `heading` says it all in 2D)."""
        forward = getattr(state, "forward", None)
        return {} if forward is None else {"forward": np.asarray(forward, dtype=float).tolist()}

    def _warnings(self, physics) -> dict[str, int]:
        """physics.warnings(), recomputed only when MuJoCo's counters moved (it is slow)."""
        total = int(physics.data.ptr.warning.number.sum())
        if total != self._warning_total:
            self._warning_total = total
            self._warning_counts = physics.warnings()
        return dict(self._warning_counts)

    def _new_cells(self, shared_map) -> np.ndarray | None:
        """(K, dims) grid cells marked as obstacles since the last tick, or None."""
        if self._map_seen is None:
            self._map_seen = np.zeros_like(shared_map.obstacle)
        if shared_map.version == self._map_version:
            return None
        self._map_version = shared_map.version
        new = shared_map.obstacle & ~self._map_seen
        flat = np.flatnonzero(new)  # np.argwhere is ~10x slower on a grid
        if not len(flat):
            return None
        self._map_seen |= new
        return np.stack(np.unravel_index(flat, new.shape), axis=1)

    def _map(self, t: float, ns: int, cells: np.ndarray | None, cell: float) -> None:
        if cells is not None:
            self._map_points.append(((cells + 0.5) * cell).astype(np.float32))
            self._put_json("/map/updates", ns, {"t": t, "cell": cell, "cells": cells.tolist()})
            self._map_dirty = True
        if self._map_dirty and t - self._last_map_publish >= MAP_EVERY_S - 1e-9:
            self._map_points = [np.concatenate(self._map_points)]
            data = self._map_points[0].tobytes()
            self._put("/map", ns, self._cloud(ns, self._hit_fields, 4 * self.dims, data))
            self._map_dirty = False
            self._last_map_publish = t

    def _new_events(self, events) -> list:
        """The episode's events (controller and metrics) emitted since the last tick."""
        new = events.since(self._events_seen)
        self._events_seen += len(new)
        return new

    def _event(self, ns: int, time_s: float, kind: str, data: dict, level: int = Log.INFO) -> None:
        text = f"{kind}: " + ", ".join(f"{k}={_short(v)}" for k, v in data.items())
        log = Log(level=level, message=text, name="socs_mj", file="", line=0)
        _set_stamp(log.timestamp, ns)
        self._put("/events", ns, log.SerializeToString())
        self._put_json("/events/json", ns, {"t": time_s, "kind": kind, "data": data})

    # --------------------------------------------------------------- closing
    def close(self, summary: dict | None = None) -> None:
        """Write the summary (if any), finish the index and close the file; idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            if summary is not None:
                ns = _ns(float(summary.get("finish_time_s") or 0.0))
                self._put("/summary", ns, json.dumps(summary).encode())
            self._writer.finish()
        finally:
            self._file.close()


def _short(value) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, list) and len(value) > 6:
        return f"[{len(value)} items]"
    return str(value)


# ----------------------------------------------------------------- scene markup
def static_scene(scenario: Scenario, ns: int) -> SceneUpdate:
    """Obstacles (prisms), arena walls, goal and depot, kept for the whole run."""
    if scenario.dims == 3:
        return water_scene(scenario, ns)
    update = SceneUpdate()
    sx, sy = scenario.arena.size[:2]
    walls = _entity(update, ns, "arena")
    loop = walls.lines.add(type=2, thickness=0.1, scale_invariant=False)  # LINE_LOOP
    loop.pose.orientation.w = 1.0
    loop.color.CopyFrom(_color(0.45, 0.45, 0.5))
    for x, y in ((0, 0), (sx, 0), (sx, sy), (0, sy)):
        loop.points.add(x=x, y=y, z=0.05)
    floor = walls.cubes.add()
    _place(floor, sx / 2, sy / 2, -0.01)
    floor.pose.orientation.w = 1.0
    floor.size.x, floor.size.y, floor.size.z = sx, sy, 0.01
    floor.color.CopyFrom(_color(0.9, 0.9, 0.87))
    obstacles = _entity(update, ns, "obstacles")
    tris = obstacles.triangles.add()
    tris.pose.orientation.w = 1.0
    tris.color.CopyFrom(_color(0.3, 0.32, 0.38))
    for obstacle in scenario.obstacles:
        _prism(tris, obstacle.polygon, OBSTACLE_HEIGHT)
    goal = _entity(update, ns, "goal")
    gx, gy = scenario.goal.center[:2]
    disc = goal.cylinders.add()
    _place(disc, gx, gy, 0.005)
    disc.pose.orientation.w = 1.0
    d = 2 * scenario.goal.radius
    disc.size.x, disc.size.y, disc.size.z = d, d, 0.01
    disc.bottom_scale = disc.top_scale = 1.0
    disc.color.CopyFrom(_color(0.2, 0.75, 0.3, 0.45))
    depot = _entity(update, ns, "depot")
    (dx, dy), (wx, wy) = scenario.depot.center[:2], scenario.depot.size[:2]
    box = depot.cubes.add()
    _place(box, dx, dy, 0.005)
    box.pose.orientation.w = 1.0
    box.size.x, box.size.y, box.size.z = wx, wy, 0.01
    box.color.CopyFrom(_color(0.3, 0.45, 0.85, 0.35))
    return update


def _place(primitive, x: float, y: float, z: float) -> None:
    position = primitive.pose.position
    position.x, position.y, position.z = float(x), float(y), float(z)


def _entity(update: SceneUpdate, ns: int, name: str) -> SceneEntity:
    entity = update.entities.add(frame_id=FRAME, id=name)
    _set_stamp(entity.timestamp, ns)
    return entity


def water_scene(scenario: Scenario, ns: int) -> SceneUpdate:
    """The 3D scene: the arena's box (seabed, translucent surface, edges), the rock
    prisms with their z extents, the ship's ball and the depot's box."""
    update = SceneUpdate()
    sx, sy, sz = scenario.arena.size
    arena = _entity(update, ns, "arena")
    for z, color in ((-0.01, _color(0.76, 0.7, 0.55)), (sz, _color(0.35, 0.6, 0.85, 0.15))):
        face = arena.cubes.add()
        _place(face, sx / 2, sy / 2, z)
        face.pose.orientation.w = 1.0
        face.size.x, face.size.y, face.size.z = sx, sy, 0.01
        face.color.CopyFrom(color)
    edges = arena.lines.add(type=1, thickness=0.05, scale_invariant=False)  # LINE_LIST
    edges.pose.orientation.w = 1.0
    edges.color.CopyFrom(_color(0.45, 0.45, 0.5))
    corners = [(0, 0), (sx, 0), (sx, sy), (0, sy)]
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1], strict=True):
        for z in (0.0, sz):
            edges.points.add(x=x0, y=y0, z=z)
            edges.points.add(x=x1, y=y1, z=z)
        edges.points.add(x=x0, y=y0, z=0.0)
        edges.points.add(x=x0, y=y0, z=sz)
    rocks = _entity(update, ns, "obstacles")
    tris = rocks.triangles.add()
    tris.pose.orientation.w = 1.0
    tris.color.CopyFrom(_color(0.3, 0.32, 0.38))
    for obstacle in scenario.obstacles:
        _prism(tris, obstacle.polygon, obstacle.z[1], obstacle.z[0])
    ship = _entity(update, ns, "goal").spheres.add()
    _place(ship, *scenario.goal.center)
    ship.pose.orientation.w = 1.0
    ship.size.x = ship.size.y = ship.size.z = 2 * scenario.goal.radius
    ship.color.CopyFrom(_color(0.2, 0.75, 0.3, 0.3))
    box = _entity(update, ns, "depot").cubes.add()
    _place(box, *scenario.depot.center)
    box.pose.orientation.w = 1.0
    box.size.x, box.size.y, box.size.z = scenario.depot.size
    box.color.CopyFrom(_color(0.3, 0.45, 0.85, 0.35))
    return update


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
        self.arrow.color.CopyFrom(_color(0.1, 0.2, 0.6))
        self.goal = _entity(self.update, 0, "temporary_goal")
        self.marker = None

    def _arcs(self, slots: np.ndarray, groups: list) -> None:
        """Each formation's arc through its own slots (slots come group after group)."""
        if len(self.strips) != len(groups):
            del self.formation.lines[:]
            self.strips = []
            for _ in groups:
                strip = self.formation.lines.add(type=0, thickness=0.04)  # LINE_STRIP
                strip.pose.orientation.w = 1.0
                strip.color.CopyFrom(_color(0.1, 0.2, 0.6))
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

    def message(self, flock: dict, slots, robot_xy: np.ndarray, ns: int) -> bytes:
        """The serialized SceneUpdate for one tick, from its /flock fields and slots."""
        for entity in (self.robots, self.formation, self.goal):
            _set_stamp(entity.timestamp, ns)
        for sphere, (x, y, *z) in zip(self.spheres, robot_xy.tolist(), strict=True):
            position = sphere.pose.position
            position.x, position.y, position.z = x, y, z[0] if z else ROBOT_Z
        members = tuple(flock["members"])
        if members != self.member:
            self.member = members
            inside = set(members)
            for index, sphere in enumerate(self.spheres):
                c = sphere.color
                c.r, c.g, c.b, c.a = self.MEMBER if index in inside else self.IDLE
        self._arcs(np.asarray(slots, dtype=float), flock.get("groups") or [flock["members"]])
        pose = self.arrow.pose
        pose.position.x, pose.position.y, pose.position.z = (*flock["centre"], 0.05)[:3]
        _orient_arrow(pose.orientation, flock)
        goal = flock["temporary_goal"]
        if goal is None and self.marker is not None:
            del self.goal.cylinders[:]
            self.marker = None
        elif goal is not None:
            if self.marker is None:
                self.marker = self.goal.cylinders.add(bottom_scale=1.0, top_scale=1.0)
                self.marker.pose.orientation.w = 1.0
                self.marker.size.x = self.marker.size.y = 0.25
                self.marker.size.z = 0.6
                self.marker.color.CopyFrom(_color(0.58, 0.0, 0.83, 0.9))
            position = self.marker.pose.position
            position.x, position.y, position.z = (*goal, 0.3)[:3]
        return self.update.SerializeToString()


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


# ------------------------------------------------------------------------ reader
@dataclass
class RunLog:
    """What a socs_mj log holds, as arrays and plain dicts."""

    path: Path
    metadata: dict[str, str]
    scenario_text: str
    complete: bool
    times: np.ndarray  # (T,) simulated seconds of the recorded ticks
    robot_xy: np.ndarray  # (T, N, dims)
    robot_vel: np.ndarray  # (T, N, dims)
    particle_xy: np.ndarray  # (T, M, dims)
    flock: list[dict]  # (T,) /flock messages
    events: list[dict] = field(default_factory=list)
    map_updates: list[dict] = field(default_factory=list)
    summary: dict | None = None
    error: str = ""  # why reading stopped early, for truncated files
    topic_counts: dict[str, int] = field(default_factory=dict)

    @property
    def seed(self) -> int:
        return int(self.metadata["seed"])

    @property
    def overrides(self) -> dict:
        return json.loads(self.metadata.get("overrides", "{}"))

    def scenario(self) -> Scenario:
        """The scenario as it was run: the attached file plus the logged overrides."""
        source = f"{self.path}:{SCENARIO_ATTACHMENT}"
        return parse_scenario(self.scenario_text, source, self.overrides or None)

    @property
    def ticks(self) -> int:
        return len(self.times)

    def obstacle_cells(self) -> tuple[np.ndarray, float]:
        """(K, dims) integer cells the map marked as obstacles, and the cell size."""
        cells = [u["cells"] for u in self.map_updates if u["cells"]]
        cell = self.map_updates[0]["cell"] if self.map_updates else 0.1
        if not cells:
            return np.zeros((0, int(self.metadata.get("dims", 2))), dtype=int), cell
        return np.unique(np.concatenate([np.asarray(c, dtype=int) for c in cells]), axis=0), cell


def read_records(path: str | Path) -> tuple[list, bool, str]:
    """Every record of the file in order, whether it ended properly, and why it stopped.

    A file cut short (a killed writer) yields the records of its finished chunks and
    the error that stopped the reading. Raises LogError if it is not MCAP at all.
    """
    records: list = []
    complete = False
    error = ""
    try:
        with open(path, "rb") as stream:
            reader = StreamReader(stream)
            try:
                for record in reader.records:
                    records.append(record)
                    if isinstance(record, Footer):
                        complete = True
            except Exception as err:  # a cut file ends in any kind of broken record
                if not records:
                    detail = "" if isinstance(err, InvalidMagic) else f" ({_why(err)})"
                    raise LogError(f"{path}: not an MCAP file{detail}") from None
                error = _why(err) or type(err).__name__
    except OSError as err:
        raise LogError(f"{path}: cannot read: {err.strerror or err}") from None
    except (McapError, EOFError, ValueError) as err:
        raise LogError(f"{path}: not an MCAP file ({_why(err)})") from None
    if not records or not isinstance(records[0], Header):
        raise LogError(f"{path}: not an MCAP file")
    return records, complete, error


def _why(err: Exception) -> str:
    return str(err).splitlines()[0] if str(err) else type(err).__name__


def read_log(path: str | Path) -> RunLog:
    """Read a socs_mj log, complete or cut short; LogError (one line) if it is not one."""
    path = Path(path)
    records, complete, error = read_records(path)
    header = records[0]
    metadata = next(
        (r.metadata for r in records if isinstance(r, Metadata) and r.name == METADATA_NAME), None
    )
    if header.profile != PROFILE or metadata is None or metadata.get("format") != FORMAT:
        raise LogError(f"{path}: an MCAP file, but not a socs_mj log (profile {header.profile!r})")
    text = next(
        (r.data for r in records if isinstance(r, Attachment) and r.name == SCENARIO_ATTACHMENT),
        None,
    )
    if text is None:
        raise LogError(f"{path}: socs_mj log without its scenario attachment")
    channels = {r.id: r.topic for r in records if isinstance(r, Channel)}
    by_topic: dict[str, list[bytes]] = {}
    for record in records:
        if isinstance(record, Message):
            by_topic.setdefault(channels.get(record.channel_id, "?"), []).append(record.data)
    n, m, d = int(metadata["robots"]), int(metadata["particles"]), int(metadata.get("dims", 2))
    robots = [np.frombuffer(_cloud_data(d), dtype=np.float64) for d in by_topic.get("/robots", [])]
    particles = [
        np.frombuffer(_cloud_data(d), dtype=np.float64) for d in by_topic.get("/particles", [])
    ]
    flock = [json.loads(d) for d in by_topic.get("/flock", [])]
    ticks = min(len(robots), len(particles), len(flock))  # a cut may split the last tick
    robot_state = np.array(robots[:ticks]).reshape(ticks, n, 2 * d)
    summaries = by_topic.get("/summary", [])
    return RunLog(
        path=path,
        metadata=dict(metadata),
        scenario_text=text.decode("utf-8"),
        complete=complete and any(isinstance(r, DataEnd) for r in records),
        times=np.array([f["t"] for f in flock[:ticks]]),
        robot_xy=robot_state[..., :d].copy(),
        robot_vel=robot_state[..., d:].copy(),
        particle_xy=np.array(particles[:ticks]).reshape(ticks, m, d),
        flock=flock[:ticks],
        events=[json.loads(d) for d in by_topic.get("/events/json", [])],
        map_updates=[json.loads(d) for d in by_topic.get("/map/updates", [])],
        summary=json.loads(summaries[-1]) if summaries else None,
        error=error,
        topic_counts={topic: len(data) for topic, data in by_topic.items()},
    )


def _cloud_data(data: bytes) -> bytes:
    cloud = PointCloud()
    cloud.ParseFromString(data)
    return cloud.data


def salvage(src: str | Path, dst: str | Path) -> int:
    """Rewrite what can be read of `src` (e.g. a killed run's log) as a valid, indexed `dst`.

    Returns the number of messages kept.
    """
    records, _, _ = read_records(src)
    header = records[0]
    kept = 0
    with open(dst, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile=header.profile, library=header.library)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for record in records:
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
            elif isinstance(record, Channel) and record.id not in channels:
                channels[record.id] = writer.register_channel(
                    record.topic,
                    record.message_encoding,
                    schemas.get(record.schema_id, 0),
                    record.metadata,
                )
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(
                    channels[record.channel_id],
                    record.log_time,
                    record.data,
                    record.publish_time,
                    record.sequence,
                )
                kept += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time,
                    record.log_time,
                    record.name,
                    record.media_type,
                    record.data,
                )
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, record.metadata)
            elif isinstance(record, DataEnd):
                break
        writer.finish()
    return kept
