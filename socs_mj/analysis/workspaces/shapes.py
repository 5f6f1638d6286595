"""Obstacle outlines the families are built from, in metres, counter-clockwise.

Each is drawn in a local frame and then turned and moved (`placed`); coordinates are
rounded to the centimetre, as a person would write them, and a shape that rounding
breaks is dropped by the caller's checks.
"""

from __future__ import annotations

import numpy as np

DECIMALS = 2


def placed(outline: np.ndarray, centre, angle: float) -> np.ndarray:
    """The local outline turned by `angle` (rad) about its origin and moved to `centre`."""
    c, s = np.cos(angle), np.sin(angle)
    turned = outline @ np.array([[c, s], [-s, c]])
    return np.round(turned + np.asarray(centre, dtype=float), DECIMALS)


def convex(rng: np.random.Generator, size: float) -> np.ndarray:
    """A random convex polygon (3 to 7 corners) with its long half-axis `size`, at the origin.

    Corners lie on an ellipse (a circle squashed to 0.5-1 of its width), at jittered even
    steps round it: always convex, and never a sliver.
    """
    corners = int(rng.integers(3, 8))
    angles = (np.arange(corners) + rng.uniform(-0.3, 0.3, corners)) * (2 * np.pi / corners)
    squash = rng.uniform(0.5, 1.0)
    return size * np.column_stack([np.cos(angles), squash * np.sin(angles)])


def rectangle(width: float, height: float) -> np.ndarray:
    """A width x height box centred on the origin."""
    w, h = width / 2, height / 2
    return np.array([[-w, -h], [w, -h], [w, h], [-w, h]])


def u_pocket(width: float, depth: float, thickness: float) -> np.ndarray:
    """A U open toward +y: `width` across and `depth` deep outside, walls `thickness` thick."""
    w, t = width / 2, thickness
    return np.array(
        [[-w, 0], [w, 0], [w, depth], [w - t, depth], [w - t, t], [-w + t, t], [-w + t, depth]]
        + [[-w, depth]],
        dtype=float,
    )


def pocket_inside(outline: np.ndarray) -> tuple[np.ndarray, float]:
    """The middle of a u_pocket outline's inside (local frame) and the inside's width."""
    inner_right, inner_left, depth = outline[4, 0], outline[5, 0], outline[2, 1]
    floor = outline[4, 1]
    return np.array([0.0, (floor + depth) / 2]), float(inner_right - inner_left)


def l_shape(long_arm: float, short_arm: float, thickness: float) -> np.ndarray:
    """An L with its corner at the origin, arms along +x and +y."""
    t = thickness
    return np.array(
        [[0, 0], [long_arm, 0], [long_arm, t], [t, t], [t, short_arm], [0, short_arm]], dtype=float
    )
