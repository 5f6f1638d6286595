"""Reading a socs_mj log back: every record of the file, or the run as arrays and dicts."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from mcap.exceptions import InvalidMagic, McapError
from mcap.records import Attachment, Channel, DataEnd, Footer, Header, Message, Metadata
from mcap.stream_reader import StreamReader

from socs_mj.config import Scenario, parse_scenario
from socs_mj.io.log.schema import FORMAT, METADATA_NAME, PROFILE, SCENARIO_ATTACHMENT, LogError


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
