"""The compiled INASY step (numba): one call per robot step, no allocation.

Layout of the arrays the step reads and writes (all preallocated by :class:`teacher.Inasy`):

* ``W`` (2, n, n): learned weights, ``W[0]`` aversive, ``W[1]`` appetitive; only the band
  ``|j - k| <= field`` is ever used or changed.
* ``work`` (8, n): rows ``S_AV, S_AP`` (CS now), ``E_AV, E_AP`` (CS traces), ``U_AV, U_AP`` (US),
  ``C_AV, C_AP`` (response-unit activity) — kept so that viewers can show them.
* ``st`` (5,): short-term state: aversive episode side (+1 left, -1 right, 0 none), drift
  turn (deg), contact bearing (deg, relative to the heading), in-contact flag, post-capture
  escape side (kept until the aversive episode ends; 0 none).
* ``p``: :meth:`InasyParams.packed`.
"""

from __future__ import annotations

import math

from numba import njit

S_AV, S_AP, E_AV, E_AP, U_AV, U_AP, C_AV, C_AP = range(8)
ST_SIDE, ST_DRIFT, ST_CONTACT_BEARING, ST_IN_CONTACT, ST_ESCAPE = range(5)


@njit(cache=True, nogil=True)
def _sector(bearing, n, fov):
    if n == 1:
        return 0
    j = int(round((bearing + fov / 2.0) / (fov / (n - 1))))
    return min(max(j, 0), n - 1)


@njit(cache=True, nogil=True)
def _put_us(row, j, spread):
    n = row.shape[0]
    row[j] = 1.0
    if j > 0 and row[j - 1] < spread:
        row[j - 1] = spread
    if j + 1 < n and row[j + 1] < spread:
        row[j + 1] = spread


@njit(cache=True, nogil=True)
def _free_space(dist, angles):
    """The summed distance readings of the left (positive bearing) and right rays."""
    left = 0.0
    right = 0.0
    for k in range(dist.shape[0]):
        if angles[k] > 0.0:
            left += dist[k]
        elif angles[k] < 0.0:
            right += dist[k]
    return left, right


@njit(cache=True, nogil=True)
def inasy_step(dist, colour, collision, blocked, collision_bearing, captured, capture_bearing,
               learning, xi, W, work, st, p, angles, fov):
    """One INASY step: CS and US in, conditioning (if ``learning``), the turn (deg) out.

    ``xi`` is a standard normal draw for the exploration drift.
    """
    n = dist.shape[0]
    theta = p[0]
    field = int(p[1])
    eta_av = p[2]
    eps_av = p[3]
    eta_ap = p[4]
    eps_ap = p[5]
    trace_av = p[6]
    trace_ap = p[7]
    spread = p[8]
    av_turn = p[9]
    av_floor = p[10]
    frontal = p[11]
    ap_gain = p[12]
    drift_std = p[13]
    drift_tau = p[14]
    max_turn = p[15]
    bearing_h = p[16] > 0.0
    ap_reflex = p[17]
    ap_blend = p[18]
    side_free = p[19] > 0.0
    hysteresis = p[20]
    handedness = p[21]
    occl = p[22]
    occl_gate = p[23]
    fr_gain = p[24]
    fr_p0 = p[25]
    fr_deg = p[26]
    fr_occl_only = p[27] > 0.0
    escape_side = p[28]

    # Conditioned stimuli: proximity on blue rays (aversive), yellow rays (appetitive), traces.
    for k in range(n):
        c = colour[k]
        s_av = 1.0 - dist[k] if c < -0.5 else 0.0
        s_ap = 1.0 if c > 0.5 else 0.0
        work[S_AV, k] = s_av
        work[S_AP, k] = s_ap
        e = trace_av * work[E_AV, k]
        work[E_AV, k] = s_av if s_av > e else e
        e = trace_ap * work[E_AP, k]
        work[E_AP, k] = s_ap if s_ap > e else e
        work[U_AV, k] = 0.0
        work[U_AP, k] = 0.0

    if occl > 0.0:
        # The walls a target occludes: a yellow ray takes ``occl`` x the aversive CS of the
        # nearest blue rays on either side (their mean) -- only while attraction is active
        # (the appetitive units' summed activity of the previous step at least ``occl_gate``;
        # 0: always), so the walls behind a corner target count before it vanishes.
        ap_prev = 0.0
        for k in range(n):
            ap_prev += work[C_AP, k]
        if occl_gate <= 0.0 or ap_prev >= occl_gate:
            for k in range(n):
                if colour[k] <= 0.5:
                    continue
                a = -1.0
                for q in range(k - 1, -1, -1):
                    if colour[q] < -0.5:
                        a = 1.0 - dist[q]
                        break
                bb = -1.0
                for q in range(k + 1, n):
                    if colour[q] < -0.5:
                        bb = 1.0 - dist[q]
                        break
                v = 0.0
                if a >= 0.0 and bb >= 0.0:
                    v = 0.5 * (a + bb)
                elif a >= 0.0:
                    v = a
                elif bb >= 0.0:
                    v = bb
                v *= occl
                work[S_AV, k] = v
                e = trace_av * work[E_AV, k]
                work[E_AV, k] = v if v > e else e

    # Unconditioned stimuli: a collision (and the contact it starts, while the robot stays
    # blocked) on the contact sector; a capture on the target's sector.
    if collision:
        st[ST_CONTACT_BEARING] = collision_bearing
        st[ST_IN_CONTACT] = 1.0
    elif not blocked:
        st[ST_IN_CONTACT] = 0.0
    if st[ST_IN_CONTACT] > 0.0:
        _put_us(work[U_AV], _sector(st[ST_CONTACT_BEARING], n, fov), spread)
    if captured:
        _put_us(work[U_AP], _sector(capture_bearing, n, fov), spread)
        st[ST_ESCAPE] = escape_side
    if st[ST_IN_CONTACT] > 0.0:
        st[ST_ESCAPE] = 0.0  # a contact hands the side back to the contact reflex
    if fr_gain > 0.0:
        # Innate frontal proximity reflex: the aversive CS on a frontal ray (blue proximity, and
        # with ``occluded_aversive`` the walls a target hides) beyond ``fr_p0`` is itself a US
        # for that ray's unit, scaled so that proximity 1 gives ``fr_gain``; with ``fr_occl_only``
        # only on yellow rays (the occluded CS).
        for k in range(n):
            if abs(angles[k]) <= fr_deg and (not fr_occl_only or colour[k] > 0.5):
                v = work[S_AV, k] - fr_p0
                if v > 0.0:
                    work[U_AV, k] += fr_gain * v / (1.0 - fr_p0)
    if ap_reflex > 0.0:
        # Innate appetitive reflex: yellow seen close on ray k is itself a US for unit k.
        for k in range(n):
            if colour[k] > 0.5 and dist[k] <= ap_reflex:
                work[U_AP, k] = 1.0

    # Response units (local receptive fields) and Hebbian conditioning with per-unit forgetting.
    sum_av = 0.0
    bear_av = 0.0
    sum_ap = 0.0
    bear_ap = 0.0
    for m in range(2):
        s_row = S_AV if m == 0 else S_AP
        e_row = E_AV if m == 0 else E_AP
        u_row = U_AV if m == 0 else U_AP
        c_row = C_AV if m == 0 else C_AP
        eta = eta_av if m == 0 else eta_ap
        eps = eps_av if m == 0 else eps_ap
        for j in range(n):
            lo = j - field if j - field > 0 else 0
            hi = j + field + 1 if j + field + 1 < n else n
            h = work[u_row, j]
            for k in range(lo, hi):
                h += W[m, j, k] * work[s_row, k]
            cj = 0.0
            if h >= theta:
                cj = h if h < 1.0 else 1.0
            work[c_row, j] = cj
            if cj > 0.0:
                if m == 0:
                    g = h if bearing_h else cj  # h: the nearer side keeps its larger drive
                    sum_av += g
                    bear_av += g * angles[j]
                else:
                    sum_ap += cj
                    bear_ap += cj * angles[j]
                if learning:
                    for k in range(lo, hi):
                        W[m, j, k] += (eta * cj * work[e_row, k] - eps * cj * W[m, j, k]) / n

    # Motor: aversion inhibits attraction (all but a fraction ``ap_blend`` of it); with neither,
    # go straight with a slow drift.
    if sum_av > 0.0:
        b = bear_av / sum_av
        if st[ST_ESCAPE] != 0.0:
            st[ST_SIDE] = st[ST_ESCAPE]
        elif side_free:
            left, right = _free_space(dist, angles)
            if st[ST_IN_CONTACT] > 0.0:
                # The innate reflex: in contact, turn away from the contact point.
                if st[ST_SIDE] == 0.0:
                    st[ST_SIDE] = -1.0 if st[ST_CONTACT_BEARING] > 0.0 else 1.0
            else:
                left += handedness
                if st[ST_SIDE] == 0.0:
                    st[ST_SIDE] = 1.0 if left >= right else -1.0
                elif st[ST_SIDE] > 0.0 and right > left + hysteresis:
                    st[ST_SIDE] = -1.0
                elif st[ST_SIDE] < 0.0 and left > right + hysteresis:
                    st[ST_SIDE] = 1.0
        elif abs(b) >= frontal:
            st[ST_SIDE] = -1.0 if b > 0.0 else 1.0
        elif st[ST_SIDE] == 0.0:
            left, right = _free_space(dist, angles)
            st[ST_SIDE] = 1.0 if left >= right else -1.0
        turn = st[ST_SIDE] * av_turn * (av_floor + (1.0 - av_floor) * math.cos(math.radians(b)))
        if ap_blend > 0.0 and sum_ap > 0.0:
            turn += ap_blend * ap_gain * bear_ap / sum_ap
    else:
        st[ST_SIDE] = 0.0
        st[ST_ESCAPE] = 0.0
        if sum_ap > 0.0:
            turn = ap_gain * bear_ap / sum_ap
        else:
            st[ST_DRIFT] = st[ST_DRIFT] * (1.0 - 1.0 / drift_tau) + drift_std * math.sqrt(2.0 / drift_tau) * xi
            turn = st[ST_DRIFT]
    if turn > max_turn:
        turn = max_turn
    elif turn < -max_turn:
        turn = -max_turn
    if st[ST_IN_CONTACT] > 0.0:
        # The contact point stays put while the robot turns in place: in the robot's frame it
        # moves by -turn.
        st[ST_CONTACT_BEARING] -= turn
    return turn
