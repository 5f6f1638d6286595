"""The log writer: a run observer that records every control tick into one MCAP file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from socs_mj.config import Scenario
from socs_mj.core.resources import tasks_dir
from socs_mj.core.version import __version__
from socs_mj.io.log.scene import FlockScene, static_scene
from socs_mj.io.log.schema import (
    F32,
    F64,
    FORMAT,
    FRAME,
    JSON_TOPICS,
    MAP_EVERY_S,
    METADATA_NAME,
    PROFILE,
    PROTO_TOPICS,
    SCENARIO_ATTACHMENT,
    json_stamp,
    nanoseconds,
    packed_fields,
    set_stamp,
)
from socs_mj.io.log.snapshot import TickSnapshot

_ENCODE = json.JSONEncoder(separators=(",", ":"), check_circular=False).encode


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
        mirror=None,
    ):
        """`mirror` (socs_mj.io.live.LiveView) gets every channel and message too."""
        self.path = Path(path)
        self.mirror = mirror
        self.scenario = scenario
        self.seed = int(seed)
        self.flush_every_s = flush_every_s
        self.dims = scenario.dims
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._channels = self._start(overrides)
        self._init_tracking()
        self._init_encoding()
        self._writer.flush()

    # --------------------------------------------------------------- opening
    def _start(self, overrides: dict | None) -> dict[str, int]:
        """Header, channels, the scenario attachment and the run's metadata."""
        self._writer.start(profile=PROFILE, library=f"socs_mj {__version__}")
        channels = self._register()
        self._writer.add_attachment(
            create_time=0,
            log_time=0,
            name=SCENARIO_ATTACHMENT,
            media_type="application/toml",
            data=self.scenario.text.encode("utf-8"),
        )
        self._writer.add_metadata(METADATA_NAME, self._metadata(overrides))
        return channels

    def _metadata(self, overrides: dict | None) -> dict[str, str]:
        """What re-running the episode needs besides the scenario file, as strings."""
        scenario = self.scenario
        return {
            "format": FORMAT,
            "package_version": __version__,
            "mujoco_version": mujoco.__version__,
            "seed": str(self.seed),
            "scenario": scenario.name,
            "scenario_source": portable_source(scenario.source),
            "overrides": json.dumps(overrides or {}, sort_keys=True, default=str),
            "robots": str(scenario.robots.count),
            "particles": str(scenario.particles_total),
            "control_hz": repr(float(scenario.sim.control_hz)),
            "dims": str(scenario.dims),
        }

    def _register(self) -> dict[str, int]:
        """One schema and channel per topic, protobuf first, in the tables' order."""
        topics = [
            (topic, "protobuf", cls.DESCRIPTOR.full_name, "protobuf", _descriptor(cls))
            for topic, cls in PROTO_TOPICS.items()
        ] + [
            (topic, "json", body["title"], "jsonschema", json.dumps(body).encode())
            for topic, body in JSON_TOPICS.items()
        ]
        channels = {}
        for topic, encoding, name, schema_encoding, data in topics:
            schema = self._writer.register_schema(name=name, encoding=schema_encoding, data=data)
            channels[topic] = self._writer.register_channel(topic, encoding, schema)
            if self.mirror is not None:
                self.mirror.add_channel(topic, encoding, name, schema_encoding, data)
        return channels

    def _init_tracking(self) -> None:
        """What the writer remembers across ticks, to log only what is new."""
        self._written = 0
        self._closed = False
        self._last_flush = 0.0
        self._last_map_publish = -math.inf
        self._map_seen: np.ndarray | None = None
        self._map_version = -1
        self._map_dirty = False
        self._map_points: list[np.ndarray] = []
        self._events_seen = 0
        self._warning_total = 0
        self._warning_counts: dict[str, int] = {}

    def _init_encoding(self) -> None:
        """Message layouts built once and refilled every tick (building them is slow)."""
        axes = ("x", "y", "z")[: self.dims]
        self._robot_fields = packed_fields(axes + tuple(f"v{a}" for a in axes), F64)
        self._particle_fields = packed_fields(axes, F64)
        self._hit_fields = packed_fields(axes, F32)
        self._directions: np.ndarray | None = None
        self._clouds: dict[int, PointCloud] = {}
        robots = self.scenario.robots
        self._scene = FlockScene(robots.count, robots.radius, self.dims)

    # ---------------------------------------------------------------- encoding
    def _put(self, topic: str, ns: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], ns, data, ns)
        if self.mirror is not None:
            self.mirror.log(topic, ns, data)

    def _put_json(self, topic: str, ns: int, body: dict) -> None:
        body["timestamp"] = json_stamp(ns)
        self._put(topic, ns, _ENCODE(body).encode())

    def _cloud(self, ns: int, fields, stride: int, data: bytes) -> bytes:
        """A serialized PointCloud; one message per layout is kept and refilled."""
        cloud = self._clouds.get(stride)  # each layout has its own stride
        if cloud is None:
            cloud = PointCloud(frame_id=FRAME, point_stride=stride, fields=fields)
            cloud.pose.orientation.w = 1.0
            self._clouds[stride] = cloud
        set_stamp(cloud.timestamp, ns)
        cloud.data = data
        return cloud.SerializeToString()

    # ---------------------------------------------------------------- per tick
    def on_tick(self, task, physics) -> None:
        """Record the state after one control tick (call after reset and after each step).

        (A writer thread fed with these snapshots measured slower: the GIL handovers
        with the run's own Python cost more than the encoding saves.)
        """
        if self._directions is None:
            self._directions = np.array(task.controller.ray_directions, dtype=float)
        snapshot = TickSnapshot.take(
            task,
            physics,
            cells=self._new_cells(task.controller.map),
            events=self._new_events(task.events),
            warnings=self._warnings(physics),
        )
        self._write(snapshot)

    def _write(self, snapshot: TickSnapshot) -> None:
        """Encode and write one tick's messages; flush every flush_every_s."""
        t = snapshot.t
        ns = nanoseconds(t)
        if not self._written:
            self._put("/scene/static", ns, static_scene(self.scenario, ns).SerializeToString())
        self._written += 1
        d = self.dims
        robots, slots = snapshot.robots, snapshot.slots
        xy = robots[:, :d]
        self._put("/robots", ns, self._cloud(ns, self._robot_fields, 16 * d, robots.tobytes()))
        cloud = self._cloud(ns, self._particle_fields, 8 * d, snapshot.particles.tobytes())
        self._put("/particles", ns, cloud)
        hits = self._hits(xy, snapshot.ranges)
        self._put("/ranges", ns, self._cloud(ns, self._hit_fields, 4 * d, hits))
        self._put("/scene/flock", ns, self._scene.message(snapshot.flock, slots, xy, ns))
        self._put_json("/flock", ns, {**snapshot.flock, "slots": np.round(slots, 4).tolist()})
        self._map(t, ns, snapshot.cells, snapshot.cell)
        for event in snapshot.events:
            self._event(nanoseconds(event.time_s), event.time_s, event.kind, event.data)
        if t - self._last_flush >= self.flush_every_s - 1e-9:
            self._writer.flush()
            self._last_flush = t

    def _hits(self, xy: np.ndarray, ranges: np.ndarray) -> bytes:
        """The rays' hit points (a negative range is no hit), as float32 x, y[, z]."""
        robot, ray = np.nonzero(ranges >= 0.0)
        if not len(robot):
            return b""
        points = xy[robot] + self._directions[ray] * ranges[robot, ray][:, None]
        return points.astype(np.float32).tobytes()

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
        """New cells every tick; the whole map at most every MAP_EVERY_S (it only grows)."""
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
        """One event twice: a foxglove.Log line for people, the JSON record as data."""
        text = f"{kind}: " + ", ".join(f"{k}={_short(v)}" for k, v in data.items())
        log = Log(level=level, message=text, name="socs_mj", file="", line=0)
        set_stamp(log.timestamp, ns)
        self._put("/events", ns, log.SerializeToString())
        self._put_json("/events/json", ns, {"t": time_s, "kind": kind, "data": data})

    # ----------------------------------------------------------------- closing
    def close(self, summary: dict | None = None) -> None:
        """Write the summary (if any), finish the index and close the file; idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            if summary is not None:
                ns = nanoseconds(float(summary.get("finish_time_s") or 0.0))
                self._put("/summary", ns, json.dumps(summary).encode())
            self._writer.finish()
        finally:
            self._file.close()


def portable_source(source) -> str:
    """Where the scenario came from, as a log records it: a bundled one as
    `tasks/NAME.toml`, since the absolute path of this checkout's copy names a
    machine (the golden logs held one); any other file as it was given."""
    path = Path(str(source))
    try:
        return f"tasks/{path.resolve().relative_to(tasks_dir().resolve()).as_posix()}"
    except (OSError, ValueError):
        return str(source)


def _descriptor(cls) -> bytes:
    """A protobuf message class's schema: its serialized FileDescriptorSet."""
    return build_file_descriptor_set(cls).SerializeToString()


def _short(value) -> str:
    """A value short enough for one Log line."""
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, list) and len(value) > 6:
        return f"[{len(value)} items]"
    return str(value)
