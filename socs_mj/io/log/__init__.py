"""MCAP trajectory logs of SOCS runs: one file per episode, enough to replay or re-run it.

The topics and their schemas are documented in `socs_mj.io.log.schema`.
"""

from socs_mj.io.log.reader import RunLog, read_log, read_records
from socs_mj.io.log.salvage import salvage
from socs_mj.io.log.scene import FlockScene, static_scene, water_scene
from socs_mj.io.log.schema import FORMAT, JSON_TOPICS, PROFILE, PROTO_TOPICS, LogError
from socs_mj.io.log.writer import LogWriter

__all__ = [
    "FORMAT",
    "JSON_TOPICS",
    "PROFILE",
    "PROTO_TOPICS",
    "FlockScene",
    "LogError",
    "LogWriter",
    "RunLog",
    "read_log",
    "read_records",
    "salvage",
    "static_scene",
    "water_scene",
]
