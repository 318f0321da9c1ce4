"""Compiled geometry kernels (numba): the one implementation of ray casting and clearance.

Geometry is given as flat arrays: ``segments`` (M, 4) rows ``x0, y0, x1, y1`` for every edge of
every solid (outer wall included) and ``discs`` (K, 3) rows ``x, y, r`` for targets, with
``present`` (K,) saying which targets are in the world right now.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_NONE = 0
KIND_SOLID = 1
KIND_TARGET = 2


@njit(cache=True, nogil=True)
def cast_rays(ox, oy, angles, max_t, segments, discs, present, out_t, out_kind):
    """Cast rays from ``(ox, oy)`` at absolute ``angles`` (radians).

    For each ray, ``out_t`` receives the distance from the origin to the nearest hit with
    ``t <= max_t`` (or ``max_t`` when nothing is hit) and ``out_kind`` what it hit
    (:data:`KIND_NONE`, :data:`KIND_SOLID` or :data:`KIND_TARGET`).
    """
    n_seg = segments.shape[0]
    n_disc = discs.shape[0]
    for i in range(angles.shape[0]):
        dx = math.cos(angles[i])
        dy = math.sin(angles[i])
        best = max_t
        kind = KIND_NONE
        for j in range(n_seg):
            x0 = segments[j, 0]
            y0 = segments[j, 1]
            ex = segments[j, 2] - x0
            ey = segments[j, 3] - y0
            denom = dx * ey - dy * ex
            if denom == 0.0:
                continue
            px = x0 - ox
            py = y0 - oy
            t = (px * ey - py * ex) / denom
            if t < 0.0 or t >= best:
                continue
            s = (px * dy - py * dx) / denom
            if s < 0.0 or s > 1.0:
                continue
            best = t
            kind = KIND_SOLID
        for j in range(n_disc):
            if not present[j]:
                continue
            cx = discs[j, 0] - ox
            cy = discs[j, 1] - oy
            r = discs[j, 2]
            b = cx * dx + cy * dy
            c = cx * cx + cy * cy - r * r
            if c <= 0.0:
                t = 0.0
            else:
                disc_ = b * b - c
                if disc_ < 0.0 or b <= 0.0:
                    continue
                t = b - math.sqrt(disc_)
            if t < best:
                best = t
                kind = KIND_TARGET
        out_t[i] = best
        out_kind[i] = kind


@njit(cache=True, nogil=True)
def nearest_segment_point(px, py, segments):
    """Distance from ``(px, py)`` to the nearest segment, and that nearest point."""
    best = np.inf
    bx = px
    by = py
    for j in range(segments.shape[0]):
        x0 = segments[j, 0]
        y0 = segments[j, 1]
        ex = segments[j, 2] - x0
        ey = segments[j, 3] - y0
        length2 = ex * ex + ey * ey
        u = 0.0
        if length2 > 0.0:
            u = ((px - x0) * ex + (py - y0) * ey) / length2
            if u < 0.0:
                u = 0.0
            elif u > 1.0:
                u = 1.0
        qx = x0 + u * ex
        qy = y0 + u * ey
        d = math.hypot(px - qx, py - qy)
        if d < best:
            best = d
            bx = qx
            by = qy
    return best, bx, by


@njit(cache=True, nogil=True)
def sense_rays(ox, oy, heading_rad, rel_angles, radius, sensor_range, noise, noise_on_miss,
               segments, discs, present, colour_of_kind, out_distance, out_colour):
    """The distance and colour sensors in one pass (see :meth:`sim.Simulator.sense`).

    ``out_distance[k] = clip((t_k - radius + noise_k) / sensor_range, 0, 1)`` for a ray that hits
    something within range (``t_k`` from :func:`cast_rays`), and exactly 1 for a miss unless
    ``noise_on_miss``; ``out_colour[k] = colour_of_kind[kind_k]``.
    """
    n = rel_angles.shape[0]
    angles = np.empty(n)
    for i in range(n):
        angles[i] = heading_rad + rel_angles[i]
    t = np.empty(n)
    kind = np.empty(n, dtype=np.int64)
    cast_rays(ox, oy, angles, radius + sensor_range, segments, discs, present, t, kind)
    for i in range(n):
        hit = kind[i] != KIND_NONE
        if hit or noise_on_miss:
            surface = t[i] - radius
            if surface < 0.0:
                surface = 0.0
            reading = (surface + noise[i]) / sensor_range
            if reading < 0.0:
                reading = 0.0
            elif reading > 1.0:
                reading = 1.0
            out_distance[i] = reading
        else:
            out_distance[i] = 1.0
        out_colour[i] = colour_of_kind[kind[i]]
