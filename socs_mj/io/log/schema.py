"""MCAP trajectory logs of SOCS runs: the topics, their schemas and the encoders they share.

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

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

PROFILE = "socs_mj"
FORMAT = "socs_mj.log/1"
FRAME = "world"
SCENARIO_ATTACHMENT = "scenario.toml"
METADATA_NAME = "socs_mj"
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


def nanoseconds(time_s: float) -> int:
    """Simulated seconds as the integer nanoseconds MCAP times and stamps are in."""
    return int(round(time_s * 1e9))


def set_stamp(stamp, ns: int) -> None:
    """Fill a google.protobuf.Timestamp (FromNanoseconds is several times slower)."""
    stamp.seconds, stamp.nanos = divmod(ns, 1_000_000_000)


def json_stamp(ns: int) -> dict:
    """The ``timestamp`` of a JSON message, in the shape of the schemas' _TIME."""
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def packed_fields(names: tuple[str, ...], kind: int) -> list[PackedElementField]:
    """A point cloud's fields, one per name, packed back to back in one `kind` each."""
    size = 8 if kind == F64 else 4
    return [
        PackedElementField(name=name, offset=size * i, type=kind) for i, name in enumerate(names)
    ]


def rgba(r: float, g: float, b: float, a: float = 1.0) -> Color:
    """A Foxglove colour, opaque unless `a` says otherwise."""
    return Color(r=r, g=g, b=b, a=a)
