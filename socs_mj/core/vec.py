"""Small vector helpers the controller and the particles share."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def clip_speed(velocity: np.ndarray, limit: float) -> np.ndarray:
    """Each row of `velocity` scaled down to at most `limit` in length."""
    speed = np.sqrt(np.add.reduce(velocity * velocity, axis=-1, keepdims=True))
    return velocity * np.minimum(1.0, limit / np.maximum(speed, 1e-12))


@njit(cache=True)
def clip_vector(velocity: np.ndarray, limit: float) -> np.ndarray:
    """clip_speed of a single vector bit for bit (numpy sums a few squares left to
    right, as here), compiled: a tenth of the cost, every control tick."""
    length2 = 0.0
    for v in velocity:
        length2 += v * v
    return velocity * min(1.0, limit / max(np.sqrt(length2), 1e-12))


def length(vector: np.ndarray) -> float:
    """np.linalg.norm of a float vector bit for bit (its very dot product), without the
    checks that cost microseconds on the 2- and 3-vectors measured every tick."""
    flat = vector.ravel(order="K")
    return math.sqrt(flat.dot(flat))


def norms(vectors: np.ndarray) -> np.ndarray:
    """np.linalg.norm(vectors, axis=-1) bit for bit, without its checks (several
    microseconds a call, on the few rows the controller measures each tick)."""
    return np.sqrt(np.add.reduce(vectors * vectors, axis=-1))


@njit(cache=True)
def squared_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The squared distance of two rows, its squares summed axis by axis: the order
    numpy's row sums (norms) add in, so every compiled distance built on it matches
    them bit for bit."""
    total = 0.0
    for axis in range(len(a)):
        gap = a[axis] - b[axis]
        total += gap * gap
    return total


@njit(cache=True)
def largest_distance(a: np.ndarray, b: np.ndarray, rows: np.ndarray) -> float:
    """The longest of norms(a - b[rows]) bit for bit (its squares summed in the same
    order), compiled: a tenth of the numpy calls on the few rows the lag reads each
    tick, and the rows read in place rather than gathered first."""
    top = 0.0
    for i in range(len(a)):
        top = max(top, squared_distance(a[i], b[rows[i]]))
    return np.sqrt(top)


@njit(cache=True)
def centroid(points: np.ndarray) -> np.ndarray:
    """points.mean(axis=0) of C-ordered rows bit for bit (numpy adds such rows one
    after the other, as here, over the same count), compiled: a fraction of the cost."""
    if len(points) == 0:  # np.mean's nan, not a read past the end
        return np.full(points.shape[1], np.nan)
    total = points[0].copy()
    for i in range(1, len(points)):
        total += points[i]
    return total / len(points)


def clamp(value: float, lo: float, hi: float) -> float:
    """Scalar clip: np.clip costs microseconds per call on Python floats."""
    return float(min(max(value, lo), hi))


def float_rows(array) -> np.ndarray:
    """`array` as the C-contiguous float64 array compiled kernels take (no copy when it
    is one already)."""
    return np.ascontiguousarray(array, dtype=float)
