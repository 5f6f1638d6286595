"""What one control tick records: the state the writer encodes, read from the task at once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from socs_mj.core.events import Event


@dataclass(frozen=True, slots=True)
class TickSnapshot:
    """The state after one control tick, as read, before any encoding.

    What needs memory across ticks (the map cells and events already logged, MuJoCo's
    warning counts) the writer keeps, handing in only what is new.
    """

    t: float  # simulated seconds
    robots: np.ndarray  # (N, 2 dims): positions, then velocities
    particles: np.ndarray  # (M, dims)
    ranges: np.ndarray  # (N, rays) rangefinder distances, negative for no hit
    slots: np.ndarray  # (S, dims) formation slots, group after group
    flock: dict  # the /flock fields but slots and timestamp
    cells: np.ndarray | None  # (K, dims) obstacle cells new since the last tick, or None
    cell: float  # the map's cell size
    events: list[Event]  # emitted since the last tick

    @classmethod
    def take(
        cls, task, physics, *, cells: np.ndarray | None, events: list[Event], warnings: dict
    ) -> TickSnapshot:
        """Copy what the next step would overwrite, so encoding may come later."""
        t = float(physics.time())
        controller = task.controller
        return cls(
            t=t,
            robots=np.concatenate([physics.robot_qpos, physics.robot_qvel], axis=1),
            particles=physics.particle_qpos.copy(),
            ranges=physics.range_data.copy(),
            slots=np.array(controller.slots, dtype=float),
            flock=_flock(t, controller.state, task.metrics, warnings),
            cells=cells,
            cell=controller.map.cell,
            events=events,
        )


def _flock(t: float, state, metrics, warnings: dict[str, int]) -> dict:
    """The /flock fields, as JSON values (their order is the message's)."""
    goal = state.temporary_goal
    return {
        "t": t,
        "behaviour": state.behaviour.name.lower(),
        "behaviour_code": int(state.behaviour),
        "formed": bool(state.formed),
        "centre": np.asarray(state.centre, dtype=float).tolist(),
        "heading": float(state.heading),
        **_forward(state),
        "radius": float(state.radius),
        "span": float(state.span),
        "members": np.asarray(state.members).tolist(),
        "groups": [np.asarray(group).tolist() for group in state.groups],
        "along": float(state.along),
        "recruits": [int(robot) for robot in state.recruits],
        "transition": bool(state.transition),
        "temporary_goal": None if goal is None else np.asarray(goal.position, dtype=float).tolist(),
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
        "warnings": warnings,
    }


def _forward(state) -> dict:
    """The net's 3D heading, in 3D only (the yaw `heading` says it all in 2D)."""
    forward = getattr(state, "forward", None)
    return {} if forward is None else {"forward": np.asarray(forward, dtype=float).tolist()}
