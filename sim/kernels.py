"""Compiled geometry kernels (numba): the one implementation of ray casting and clearance.

Geometry is given as flat arrays: ``segments`` (M, 4) rows ``x0, y0, x1, y1`` for every edge of
every solid (outer wall included) and ``discs`` (K, 3) rows ``x, y, r`` for targets, with
``present`` (K,) saying which targets are in the world right now.

The simulator reaches the segments through ``walls``, a uniform grid of them built once per
world by :func:`sim.arena.build_walls`: :func:`cast_rays_indexed` tests only the
segments in the cells a ray passes through, :func:`nearest_wall` only those in rings of cells
around the point, so a step costs what is near the robot, not the world's size. They give
exactly the results of the plain loops over all segments, :func:`cast_rays` and
:func:`nearest_segment_point` (kept as the reference): the same floating-point formula on a
superset of the segments that can matter, and nearest-point ties to the lowest index.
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
    for i in range(angles.shape[0]):
        dx = math.cos(angles[i])
        dy = math.sin(angles[i])
        best = max_t
        kind = KIND_NONE
        for j in range(n_seg):
            t = segment_hit(ox, oy, dx, dy, segments, j, best)
            if t < best:
                best = t
                kind = KIND_SOLID
        best, kind = disc_hits(ox, oy, dx, dy, discs, present, best, kind)
        out_t[i] = best
        out_kind[i] = kind


@njit(cache=True, nogil=True, inline="always")
def segment_hit(ox, oy, dx, dy, segments, j, best):
    """Distance along the ray ``(ox, oy) + t (dx, dy)`` to segment ``j`` if it is hit with
    ``0 <= t < best``; otherwise ``best``."""
    x0 = segments[j, 0]
    y0 = segments[j, 1]
    ex = segments[j, 2] - x0
    ey = segments[j, 3] - y0
    denom = dx * ey - dy * ex
    if denom == 0.0:
        return best
    px = x0 - ox
    py = y0 - oy
    t = (px * ey - py * ex) / denom
    if t < 0.0 or t >= best:
        return best
    s = (px * dy - py * dx) / denom
    if s < 0.0 or s > 1.0:
        return best
    return t


@njit(cache=True, nogil=True, inline="always")
def disc_hits(ox, oy, dx, dy, discs, present, best, kind):
    """The nearest present target disc hit before ``best``: (distance, kind), else (best, kind)."""
    for j in range(discs.shape[0]):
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
    return best, kind


@njit(cache=True, nogil=True)
def nearest_segment_point(px, py, segments):
    """Distance from ``(px, py)`` to the nearest segment, and that nearest point."""
    best = np.inf
    bx = px
    by = py
    for j in range(segments.shape[0]):
        d, qx, qy = point_segment(px, py, segments, j)
        if d < best:
            best = d
            bx = qx
            by = qy
    return best, bx, by


@njit(cache=True, nogil=True, inline="always")
def point_segment(px, py, segments, j):
    """Distance from ``(px, py)`` to segment ``j``, and the segment's point nearest to it."""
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
    return math.hypot(px - qx, py - qy), qx, qy


@njit(cache=True, nogil=True)
def sense_rays(ox, oy, heading_rad, rel_angles, radius, sensor_range, noise, noise_on_miss,
               segments, frame, grid, discs, present, colour_of_kind, out_distance, out_colour):
    """The distance and colour sensors in one pass (see :meth:`sim.Simulator.sense`).

    ``out_distance[k] = clip((t_k - radius + noise_k) / sensor_range, 0, 1)`` for a ray that hits
    something within range (``t_k`` from :func:`cast_rays`), and exactly 1 for a miss unless
    ``noise_on_miss``; ``out_colour[k] = colour_of_kind[kind_k]``. ``segments, frame, grid`` is
    the segment grid of :func:`sim.arena.build_walls` (``*arena.walls``).
    """
    n = rel_angles.shape[0]
    angles = np.empty(n)
    for i in range(n):
        angles[i] = heading_rad + rel_angles[i]
    t = np.empty(n)
    kind = np.empty(n, dtype=np.int64)
    cast_rays_indexed(ox, oy, angles, radius + sensor_range, segments, frame, grid, discs, present, t, kind)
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


# ---------------------------------------------------------------- the segment grid
# walls = (segments, frame, grid), passed as three arguments (each further argument, and a tuple
# of arrays, costs a fraction of a microsecond more to pass from Python on every call):
# frame = [x0, y0, cell, eps] (float64); grid (int64) = [nx, ny, offsets (nx * ny + 1), items]:
# the segments of cell (i, j), c = i * ny + j, are grid[grid[2 + c]:grid[3 + c]] in ascending
# order. A segment is listed in every cell it passes through, widened by eps (far above
# rounding, far below any length in a world).


@njit(cache=True, nogil=True)
def column_span(ax, ay, bx, by, frame, nx):
    """The columns ``i0..i1`` (clipped to the grid) the segment a-b passes through, widened by eps."""
    x0, cell, eps = frame[0], frame[2], frame[3]
    i0 = int(math.floor((min(ax, bx) - eps - x0) / cell))
    i1 = int(math.floor((max(ax, bx) + eps - x0) / cell))
    return max(i0, 0), min(i1, nx - 1)


@njit(cache=True, nogil=True)
def row_span(ax, ay, bx, by, i, frame, ny):
    """The rows ``j0..j1`` of column ``i`` the segment a-b passes through, widened by eps
    (``j0 > j1`` when it does not pass through the column)."""
    x0, y0, cell, eps = frame[0], frame[1], frame[2], frame[3]
    left = x0 + i * cell - eps
    right = x0 + (i + 1) * cell + eps
    if ax == bx:
        if ax < left or ax > right:
            return 0, -1
        ylo, yhi = min(ay, by), max(ay, by)
    else:
        ta = (left - ax) / (bx - ax)
        tb = (right - ax) / (bx - ax)
        tlo = max(0.0, min(ta, tb))
        thi = min(1.0, max(ta, tb))
        if tlo > thi:
            return 0, -1
        ya = ay + tlo * (by - ay)
        yb = ay + thi * (by - ay)
        ylo, yhi = min(ya, yb), max(ya, yb)
    j0 = int(math.floor((ylo - eps - y0) / cell))
    j1 = int(math.floor((yhi + eps - y0) / cell))
    return max(j0, 0), min(j1, ny - 1)


@njit(cache=True, nogil=True)
def fill_grid(segments, frame, grid, counting):
    """List every segment in the cells it passes through. ``counting``: only add 1 to the
    offset slot ``grid[3 + c]`` per entry (the caller then takes the cumulative sum); else write
    the items from the offsets on. Returns the number of (cell, segment) entries."""
    nx, ny = grid[0], grid[1]
    fill = grid[2:2 + nx * ny].copy()
    total = 0
    for k in range(segments.shape[0]):
        ax, ay, bx, by = segments[k, 0], segments[k, 1], segments[k, 2], segments[k, 3]
        i0, i1 = column_span(ax, ay, bx, by, frame, nx)
        for i in range(i0, i1 + 1):
            j0, j1 = row_span(ax, ay, bx, by, i, frame, ny)
            for j in range(j0, j1 + 1):
                c = i * ny + j
                if counting:
                    grid[3 + c] += 1
                else:
                    grid[fill[c]] = k
                    fill[c] += 1
                total += 1
    return total


@njit(cache=True, nogil=True)
def cast_rays_indexed(ox, oy, angles, max_t, segments, frame, grid, discs, present, out_t, out_kind):
    """:func:`cast_rays` through the segment grid: the same results, testing only the segments
    of the cells each ray passes through, column by column from the origin and cell by cell
    along each column, stopping once the nearest hit lies before the next cell or column."""
    x0, y0, cell, eps = frame[0], frame[1], frame[2], frame[3]
    nx, ny = grid[0], grid[1]
    for r in range(angles.shape[0]):
        dx = math.cos(angles[r])
        dy = math.sin(angles[r])
        ex = ox + max_t * dx
        ey = oy + max_t * dy
        best = max_t
        kind = KIND_NONE
        if nx * ny == 1:
            i0, i1 = 0, 0
        else:
            i0, i1 = column_span(ox, oy, ex, ey, frame, nx)
        for step in range(max(i1 - i0 + 1, 0)):
            i = i0 + step if dx >= 0.0 else i1 - step
            if ny == 1:
                j0, j1 = 0, 0
            else:
                j0, j1 = row_span(ox, oy, ex, ey, i, frame, ny)
            for row in range(max(j1 - j0 + 1, 0)):
                j = j0 + row if dy >= 0.0 else j1 - row
                c = i * ny + j
                for n in range(grid[2 + c], grid[3 + c]):
                    t = segment_hit(ox, oy, dx, dy, segments, grid[n], best)
                    if t < best:
                        best = t
                        kind = KIND_SOLID
                if kind == KIND_SOLID and dy != 0.0:
                    # the rest of this column lies beyond this row: no nearer hit there
                    edge = y0 + (j + 1) * cell - eps if dy > 0.0 else y0 + j * cell + eps
                    if best < (edge - oy) / dy:
                        break
            if kind == KIND_SOLID and dx != 0.0:
                # every later column lies beyond this one: no nearer hit there
                edge = x0 + (i + 1) * cell - eps if dx > 0.0 else x0 + i * cell + eps
                if best < (edge - ox) / dx:
                    break
        best, kind = disc_hits(ox, oy, dx, dy, discs, present, best, kind)
        out_t[r] = best
        out_kind[r] = kind


@njit(cache=True, nogil=True)
def nearest_wall(px, py, segments, frame, grid, max_distance):
    """:func:`nearest_segment_point` through the segment grid, exact whenever the nearest
    segment is within ``max_distance`` (ties to the lowest index, as the plain loop); when none
    is, the distance returned is still above ``max_distance`` (a nearer segment's or inf).

    Cells are searched in square rings around the point's cell until the nearest segment found
    is closer than anything outside the rings searched (or the grid is exhausted).
    """
    x0, y0, cell, eps = frame[0], frame[1], frame[2], frame[3]
    nx, ny = grid[0], grid[1]
    ci = min(max(int(math.floor((px - x0) / cell)), 0), nx - 1)
    cj = min(max(int(math.floor((py - y0) / cell)), 0), ny - 1)
    best = np.inf
    best_k = -1
    bx = px
    by = py
    ring = 0
    while True:
        for i in range(max(ci - ring, 0), min(ci + ring, nx - 1) + 1):
            edge_column = i == ci - ring or i == ci + ring
            j = cj - ring
            while j <= cj + ring:
                if 0 <= j < ny:
                    c = i * ny + j
                    for n in range(grid[2 + c], grid[3 + c]):
                        k = grid[n]
                        d, qx, qy = point_segment(px, py, segments, k)
                        if d < best or (d == best and k < best_k):
                            best = d
                            best_k = k
                            bx = qx
                            by = qy
                j += 1 if edge_column or j == cj + ring else 2 * ring
        left, right, low, high = ci - ring <= 0, ci + ring >= nx - 1, cj - ring <= 0, cj + ring >= ny - 1
        if left and right and low and high:
            break
        bound = np.inf
        if not left:
            bound = min(bound, px - (x0 + (ci - ring) * cell))
        if not right:
            bound = min(bound, x0 + (ci + ring + 1) * cell - px)
        if not low:
            bound = min(bound, py - (y0 + (cj - ring) * cell))
        if not high:
            bound = min(bound, y0 + (cj + ring + 1) * cell - py)
        bound -= eps
        if best < bound or bound > max_distance:
            break
        ring += 1
    return best, bx, by
