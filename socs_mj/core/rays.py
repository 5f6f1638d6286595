"""Rangefinder ray directions: a circle of rays in the plane, a Fibonacci lattice in 3D.

The scene builder mounts one rangefinder per direction and the controller maps the
hits along the same directions, so both read them from here.
"""

from __future__ import annotations

import math

import numpy as np

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def ray_directions(rays: int, dims: int) -> np.ndarray:
    """(rays, dims) unit rangefinder directions: a circle in 2D, the sphere in 3D."""
    if dims == 3:
        return sphere_directions(rays)
    angles = [2 * math.pi * ray / rays for ray in range(rays)]
    return np.array([[math.cos(angle), math.sin(angle)] for angle in angles])


def sphere_directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors spread evenly over the sphere (a Fibonacci lattice).

    Rangefinder rays in 3D: every direction is within about 2.7 / sqrt(count) rad of
    one of them, and the first and last rays point nearly straight up and down.
    """
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    ring = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    azimuth = GOLDEN_ANGLE * np.arange(count)
    return np.stack([ring * np.cos(azimuth), ring * np.sin(azimuth), z], axis=1)
