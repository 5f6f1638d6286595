"""Small vector helpers the controller and the particles share."""

from __future__ import annotations

import numpy as np


def clip_speed(velocity: np.ndarray, limit: float) -> np.ndarray:
    """Each row of `velocity` scaled down to at most `limit` in length."""
    speed = np.sqrt((velocity * velocity).sum(axis=-1, keepdims=True))
    return velocity * np.minimum(1.0, limit / np.maximum(speed, 1e-12))


def clamp(value: float, lo: float, hi: float) -> float:
    """Scalar clip: np.clip costs microseconds per call on Python floats."""
    return float(min(max(value, lo), hi))
