"""Reading a socs_mj log back: every record of the file, or the run as arrays and dicts."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from google.protobuf.message import DecodeError
from mcap.records import Attachment, Channel, DataEnd, Message, Metadata

from socs_mj.config import Scenario, ScenarioError, parse_scenario
from socs_mj.core.text import shown_value
from socs_mj.io.log.integrity import Records, first_invalid_tick, read_checked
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
    error: str = ""  # why reading stopped early, for truncated or corrupt files
    topic_counts: dict[str, int] = field(default_factory=dict)
    corrupt: bool = False  # damaged, not just cut short: `ticks` stop before the damage

    @property
    def seed(self) -> int:
        return int(self.metadata["seed"])

    @property
    def overrides(self) -> dict:
        try:
            overrides = json.loads(self.metadata.get("overrides", "{}"))
        except ValueError:
            overrides = None
        if not isinstance(overrides, dict):
            raise LogError(f"{self.path}: corrupt: its logged overrides are not a JSON table")
        return overrides

    def scenario(self) -> Scenario:
        """The scenario as it was run: the attached file plus the logged overrides.

        It loaded when the run started, so a refusal now means a damaged log (or a
        scenario this version no longer accepts): LogError either way.
        """
        source = f"{self.path}:{SCENARIO_ATTACHMENT}"
        try:
            return parse_scenario(self.scenario_text, source, self.overrides or None)
        except ScenarioError as err:
            raise LogError(f"its attached scenario does not load: {err}") from None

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


def read_records(path: str | Path) -> Records:
    """Every record of the file in order, whether it ended properly, and why it stopped.

    A file cut short (a killed writer) yields the records of its finished chunks and
    the error that stopped the reading; so does a corrupt one, marked `corrupt`.
    Raises LogError if it is not MCAP at all.
    """
    return read_checked(path)


def read_log(path: str | Path) -> RunLog:
    """Read a socs_mj log, complete, cut short or corrupt; LogError (one line) if it is
    not one. Its ticks stop before the first one that is damaged or impossible."""
    path = Path(path)
    found = read_records(path)
    records = found.records
    metadata, text = _identity(path, records)
    n, m, d = _counts(path, metadata)
    by_topic = _messages(records)
    robots = _clouds(by_topic.get("/robots", []), n * 2 * d)
    particles = _clouds(by_topic.get("/particles", []), m * d)
    flock = [json.loads(d) for d in by_topic.get("/flock", [])]
    ticks = min(len(robots), len(particles), len(flock))  # a cut may split the last tick
    robot_state = np.array(robots[:ticks]).reshape(ticks, n, 2 * d)
    particle_xy = np.array(particles[:ticks]).reshape(ticks, m, d)
    times = np.array([float(f.get("t", np.nan)) for f in flock[:ticks]])
    bad = first_invalid_tick(times, robot_state[..., :d], robot_state[..., d:], particle_xy)
    if bad is not None:
        ticks = bad
        found.corrupt = True
        found.error = f"impossible state (non-finite, or time not advancing) at tick {bad}"
    summaries = by_topic.get("/summary", [])
    return RunLog(
        path=path,
        metadata=dict(metadata),
        scenario_text=text,
        complete=found.complete and any(isinstance(r, DataEnd) for r in records),
        times=times[:ticks],
        robot_xy=robot_state[:ticks, :, :d].copy(),
        robot_vel=robot_state[:ticks, :, d:].copy(),
        particle_xy=particle_xy[:ticks].copy(),
        flock=flock[:ticks],
        events=[json.loads(d) for d in by_topic.get("/events/json", [])],
        map_updates=[json.loads(d) for d in by_topic.get("/map/updates", [])],
        summary=json.loads(summaries[-1]) if summaries and not found.corrupt else None,
        error=found.error,
        topic_counts={topic: len(data) for topic, data in by_topic.items()},
        corrupt=found.corrupt,
    )


def _identity(path: Path, records: list) -> tuple[dict, str]:
    """The log's metadata and scenario text; LogError if it is not a socs_mj log."""
    header = records[0]
    metadata = next(
        (r.metadata for r in records if isinstance(r, Metadata) and r.name == METADATA_NAME), None
    )
    if header.profile != PROFILE or metadata is None or metadata.get("format") != FORMAT:
        profile = shown_value(header.profile)
        raise LogError(f"{path}: an MCAP file, but not a socs_mj log (profile {profile})")
    text = next(
        (r.data for r in records if isinstance(r, Attachment) and r.name == SCENARIO_ATTACHMENT),
        None,
    )
    if text is None:
        raise LogError(f"{path}: socs_mj log without its scenario attachment")
    try:
        return metadata, text.decode("utf-8")
    except UnicodeDecodeError:
        raise LogError(f"{path}: corrupt: its scenario attachment is not UTF-8 text") from None


def _counts(path: Path, metadata: dict) -> tuple[int, int, int]:
    """Robots, particles and dims as the metadata gives them (and the seed parses)."""
    try:
        n, m = int(metadata["robots"]), int(metadata["particles"])
        d, seed = int(metadata.get("dims", 2)), int(metadata["seed"])
    except (KeyError, ValueError):
        raise LogError(
            f"{path}: corrupt: its metadata lacks robot, particle or seed counts"
        ) from None
    if min(n, m, seed) < 0 or d not in (2, 3):
        raise LogError(f"{path}: corrupt: impossible counts in its metadata")
    return n, m, d


def _messages(records: list) -> dict[str, list[bytes]]:
    """Message payloads by topic, in file order."""
    channels = {r.id: r.topic for r in records if isinstance(r, Channel)}
    by_topic: dict[str, list[bytes]] = {}
    for record in records:
        if isinstance(record, Message):
            by_topic.setdefault(channels.get(record.channel_id, "?"), []).append(record.data)
    return by_topic


def _clouds(messages: list[bytes], values: int) -> list[np.ndarray]:
    """The float64 payloads of point clouds, up to the first that is not `values` long."""
    arrays = []
    for data in messages:
        try:
            array = np.frombuffer(_cloud_data(data), dtype=np.float64)
        except (DecodeError, ValueError):
            break
        if array.size != values:
            break
        arrays.append(array)
    return arrays


def _cloud_data(data: bytes) -> bytes:
    cloud = PointCloud()
    cloud.ParseFromString(data)
    return cloud.data
