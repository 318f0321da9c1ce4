"""The camera maths of the lab's top view (no viser here: numbers in, numbers out).

viser has no orthographic camera; a narrow field of view from far above is close to one.
Screen points follow viser's camera handle (OpenCV convention: (0, 0) top left, (1, 1)
bottom right; the camera looks along its +z).
"""

from __future__ import annotations

import math

import numpy as np

FOV_DEG = 20.0
MARGIN = 1.04               # the framed box is this much larger than the arena


def camera_for(bounds: tuple[float, float, float, float], width_px: float = 1400.0, height_px: float = 900.0,
               *, fov_deg: float = FOV_DEG):
    """A near-orthographic top view that fits ``bounds`` into a canvas of ``width_px`` x
    ``height_px``, as large as it goes (one side touches the margin): (position, look_at, fov radians).

    Half the visible height is ``dist * tan(fov / 2)``; the arena needs ``max(h, w * height / width)``.
    """
    x0, y0, x1, y1 = bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    w, h = (x1 - x0) * MARGIN, (y1 - y0) * MARGIN
    view_h = max(h, w * height_px / max(width_px, 1.0))    # world units shown from top to bottom
    fov = math.radians(fov_deg)
    dist = view_h / 2.0 / math.tan(fov / 2)
    return (cx, cy - dist * 1e-3, dist), (cx, cy, 0.0), fov


def ground_point(origin, direction) -> tuple[float, float] | None:
    """Where a ray meets z = 0 (None if it runs parallel or points away)."""
    o = np.asarray(origin, dtype=float)
    d = np.asarray(direction, dtype=float)
    if abs(d[2]) < 1e-12:
        return None
    s = -o[2] / d[2]
    if s < 0:
        return None
    p = o + s * d
    return float(p[0]), float(p[1])


def _rotation(wxyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def screen_ray(position, wxyz, fov: float, aspect: float, u: float, v: float):
    """The world ray through normalized screen point (u, v)."""
    t = math.tan(fov / 2.0)
    cam = np.array([(2 * u - 1) * t * aspect, (2 * v - 1) * t, 1.0])
    d = _rotation(wxyz) @ cam
    return np.asarray(position, dtype=float), d / np.linalg.norm(d)


def world_to_screen(position, wxyz, fov: float, aspect: float, x: float, y: float, z: float = 0.0):
    """Normalized screen point (u, v) of a world point (the inverse of :func:`screen_ray`)."""
    p = _rotation(wxyz).T @ (np.array([x, y, z], dtype=float) - np.asarray(position, dtype=float))
    t = math.tan(fov / 2.0)
    return float((p[0] / p[2] / (t * aspect) + 1) / 2), float((p[1] / p[2] / t + 1) / 2)
