"""The events of a run: one typed record, one log per episode that every emitter shares.

The controller emits what the flock decides (behaviour switches, temporary goals,
Expansion, Deformation, Split and Merge); the metrics emit what ground truth shows
(particles collected, delivered, escaping). The log writer records them all in
emission order, and the summary lists the flock's actions among them.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

CONTROLLER_KINDS = (
    "formed",
    "behaviour",
    "temporary_goal",
    "expansion_start",
    "recruit_joined",
    "expansion_end",
    "deformation_start",
    "deformation_end",
    "split",
    "merge",
    "stuck",
    "recovered",
    "given_up",
    "wall_sweep",
)
METRICS_KINDS = ("collected", "delivered", "escaped_goal", "escaped_cage")
KINDS = CONTROLLER_KINDS + METRICS_KINDS
ACTION_KINDS = CONTROLLER_KINDS[3:10]  # the flock's Expansion, Deformation, Split and Merge


def places(events, kind: str) -> np.ndarray:
    """(K, 2) where the events of `kind` happened, from their `x` and `y` (a `stuck`
    event's: where the flock's centre was), for pictures of the run."""
    points = [(e.data["x"], e.data["y"]) for e in events if e.kind == kind]
    return np.asarray(points, dtype=float).reshape(-1, 2)


@dataclass(frozen=True)
class Event:
    """Something that happened at simulated time `time_s`; `data` holds JSON values."""

    time_s: float
    kind: str
    data: dict = field(default_factory=dict)


class EventLog:
    """The episode's events in the order they were emitted."""

    def __init__(self) -> None:
        self._events: list[Event] = []

    def emit(self, time_s: float, kind: str, /, **data) -> Event:
        """Record an event; an unknown kind is a programming error, refused at once."""
        if kind not in KINDS:
            raise ValueError(f"unknown event kind {kind!r}")
        event = Event(float(time_s), kind, data)
        self._events.append(event)
        return event

    def since(self, start: int) -> list[Event]:
        """The events from index `start` on (a reader keeps its own position)."""
        return self._events[start:]

    def of_kind(self, *kinds: str) -> list[Event]:
        return [event for event in self._events if event.kind in kinds]

    def __len__(self) -> int:
        return len(self._events)

    def __iter__(self) -> Iterator[Event]:
        return iter(self._events)
