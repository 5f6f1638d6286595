"""The odometer behind v̄ of eq. 3: the formation's mean speed since it left the depot."""

from __future__ import annotations

from socs_mj.core.vec import clamp

MIN_SPEED_SHARE = 0.5  # of cruise speed: the lowest v̄ eq. 3 assumes


class Odometer:
    """Distance and time the flock's first formation has moved since it formed.

    The critical distance D_C = v̄ (T_max - t) must not promise more than the flock
    manages, nor collapse while it stands still to collect: v̄ is the measured mean
    speed, bounded to [MIN_SPEED_SHARE, 1] times the cruise speed (its intended pace).
    """

    def __init__(self, cruise_speed: float, dt: float):
        self.cruise_speed = cruise_speed
        self.dt = dt
        self.travelled = 0.0  # m
        self.moving_time = 0.0  # s

    def advance(self, speed: float) -> None:
        """One control tick at `speed` (m/s)."""
        self.travelled += speed * self.dt
        self.moving_time += self.dt

    def mean_speed(self) -> float:
        cruise = self.cruise_speed
        if self.moving_time <= 0.0:
            return cruise
        return clamp(self.travelled / self.moving_time, MIN_SPEED_SHARE * cruise, cruise)
