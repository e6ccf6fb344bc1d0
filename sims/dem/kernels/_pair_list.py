"""Verlet pair list: cell-list build, spatial sort, incidence and per-pair tables.

Rebuilt by the engine whenever :func:`sims.dem.kernels.run_steps` returns REBUILD:
:func:`wrap_positions`, :func:`spatial_order` (cache locality), :func:`build_pairs`,
:func:`transfer_springs` (tangential history carried over), :func:`build_incidence`
and :func:`build_pair_tables` (the time step's compact tables).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def wrap_positions(pos, h, per):
    """Wrap positions into the primary cell in place (Box.wrap rule, periodic axes only)."""
    h00, h01, h11 = h[0, 0], h[0, 1], h[1, 1]
    for k in range(pos.shape[0]):
        sy = pos[k, 1] / h11
        sx = (pos[k, 0] - h01 * sy) / h00
        nx = math.floor(sx + 0.5) if per[0] else 0.0
        ny = math.floor(sy + 0.5) if per[1] else 0.0
        pos[k, 0] -= h00 * nx + h01 * ny
        pos[k, 1] -= h11 * ny


@njit(cache=True)
def _try_pair(i, j, pos, radii, h, per, skin, out_i, out_j, out_img, m):
    h00, h01, h11 = h[0, 0], h[0, 1], h[1, 1]
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    sy = dy / h11
    sx = (dx - h01 * sy) / h00
    ix = -math.floor(sx + 0.5) if per[0] else 0.0
    iy = -math.floor(sy + 0.5) if per[1] else 0.0
    dx += h00 * ix + h01 * iy
    dy += h11 * iy
    rc = radii[i] + radii[j] + skin
    if dx * dx + dy * dy < rc * rc:
        if m < out_i.shape[0]:
            out_i[m] = i
            out_j[m] = j
            out_img[m, 0] = np.int64(ix)
            out_img[m, 1] = np.int64(iy)
        return m + 1
    return m


@njit(cache=True, inline="always")
def _bin_grid(radii, h, skin):
    """Bins per axis of the cell list: bins at least ``2 rmax + skin`` wide (tilted
    cells: measured across the tilted cell's width)."""
    rmax = 0.0
    for k in range(radii.shape[0]):
        if radii[k] > rmax:
            rmax = radii[k]
    cut = 2.0 * rmax + skin
    tilt = h[0, 1] / h[1, 1]
    width_x = h[0, 0] / math.sqrt(1.0 + tilt * tilt)
    return int(width_x / cut), int(h[1, 1] / cut)


@njit(cache=True, inline="always")
def _bin_of(x, y, h, nbx, nby):
    """Cell-list bin (bx, by) of a wrapped position, from its fractional coordinates."""
    sy = y / h[1, 1]
    sx = (x - h[0, 1] * sy) / h[0, 0]
    bx = min(max(int(math.floor((sx + 0.5) * nbx)), 0), nbx - 1)
    by = min(max(int(math.floor((sy + 0.5) * nby)), 0), nby - 1)
    return bx, by


@njit(cache=True)
def build_pairs(pos, radii, h, per, skin, out_i, out_j, out_img):
    """Verlet pair list (i < j, sorted by (i, j)) of pairs closer than ri+rj+skin.

    ``pos`` must already be wrapped. Uses a cell list in fractional coordinates
    (valid for tilted cells) when the cell holds at least 3 bins per axis, otherwise
    all pairs. Returns the number of pairs found; if it exceeds the capacity of the
    output arrays, nothing beyond the capacity is written and the caller retries.
    """
    n = pos.shape[0]
    nbx, nby = _bin_grid(radii, h, skin)
    m = 0
    if nbx < 3 or nby < 3:
        for i in range(n):
            for j in range(i + 1, n):
                m = _try_pair(i, j, pos, radii, h, per, skin, out_i, out_j, out_img, m)
        return m
    nbin = nbx * nby
    head = -np.ones(nbin, np.int64)
    nxt = -np.ones(n, np.int64)
    binx = np.empty(n, np.int64)
    biny = np.empty(n, np.int64)
    # insert in reverse so that each bin's linked list runs in increasing id order
    for k in range(n - 1, -1, -1):
        bx, by = _bin_of(pos[k, 0], pos[k, 1], h, nbx, nby)
        binx[k] = bx
        biny[k] = by
        b = by * nbx + bx
        nxt[k] = head[b]
        head[b] = k
    cand = np.empty(64, np.int64)
    for i in range(n):
        nc = 0
        for oy in range(-1, 2):
            by = biny[i] + oy
            if per[1]:
                by = by % nby
            elif by < 0 or by >= nby:
                continue
            for ox in range(-1, 2):
                bx = binx[i] + ox
                if per[0]:
                    bx = bx % nbx
                elif bx < 0 or bx >= nbx:
                    continue
                k = head[by * nbx + bx]
                while k >= 0:
                    if k > i:
                        if nc == cand.shape[0]:
                            bigger = np.empty(2 * nc, np.int64)
                            bigger[:nc] = cand[:nc]
                            cand = bigger
                        cand[nc] = k
                        nc += 1
                    k = nxt[k]
        # sort candidates (insertion sort; a handful of entries) for a canonical order
        for a in range(1, nc):
            v = cand[a]
            b = a - 1
            while b >= 0 and cand[b] > v:
                cand[b + 1] = cand[b]
                b -= 1
            cand[b + 1] = v
        for a in range(nc):
            m = _try_pair(i, cand[a], pos, radii, h, per, skin, out_i, out_j, out_img, m)
    return m


@njit(cache=True)
def transfer_springs(old_i, old_j, old_s, new_i, new_j, new_s):
    """Copy tangential springs from the old pair list to the new one (merge join on (i, j))."""
    a = 0
    na = old_i.shape[0]
    for b in range(new_i.shape[0]):
        bi, bj = new_i[b], new_j[b]
        while a < na and (old_i[a] < bi or (old_i[a] == bi and old_j[a] < bj)):
            a += 1
        if a < na and old_i[a] == bi and old_j[a] == bj:
            new_s[b] = old_s[a]
        else:
            new_s[b] = 0.0


@njit(cache=True)
def spatial_order(pos, radii, h, skin):
    """Permutation that sorts particles by their cell-list bin (row-major).

    ``pos`` must be wrapped. Particles that are close in space become close in
    memory, so the pair and integration kernels read their neighbours from cache
    (at N = 100 000 the arrays do not fit in it). Stable (ties keep their order),
    hence deterministic. Identity when the cell holds fewer than 3 bins per axis.
    """
    n = pos.shape[0]
    nbx, nby = _bin_grid(radii, h, skin)
    order = np.arange(n)
    if nbx < 3 or nby < 3:
        return order
    key = np.empty(n, np.int64)
    cnt = np.zeros(nbx * nby + 1, np.int64)
    for k in range(n):
        bx, by = _bin_of(pos[k, 0], pos[k, 1], h, nbx, nby)
        key[k] = by * nbx + bx
        cnt[key[k] + 1] += 1
    for b in range(nbx * nby):
        cnt[b + 1] += cnt[b]
    for k in range(n):
        order[cnt[key[k]]] = k
        cnt[key[k]] += 1
    return order


@njit(cache=True)
def build_incidence(n, pi, pj):
    """Pair tables by particle: ``iptr``, ``jptr``, ``jpair``.

    Pairs are sorted by ``i``, so the pairs whose ``i`` is particle k are
    ``iptr[k]:iptr[k+1]``; the pairs whose ``j`` is k are ``jpair[jptr[k]:jptr[k+1]]``
    (increasing pair order). The net force on k is summed in exactly this order:
    first its i-side pairs, then its j-side pairs.
    """
    m = pi.shape[0]
    iptr = np.zeros(n + 1, np.int64)
    jptr = np.zeros(n + 1, np.int64)
    for p in range(m):
        iptr[pi[p] + 1] += 1
        jptr[pj[p] + 1] += 1
    for k in range(n):
        iptr[k + 1] += iptr[k]
        jptr[k + 1] += jptr[k]
    fill = jptr[:-1].copy()
    jpair = np.empty(m, np.int64)
    for p in range(m):
        jpair[fill[pj[p]]] = p
        fill[pj[p]] += 1
    return iptr, jptr, jpair


@njit(cache=True)
def build_pair_tables(pi, pj, img, iptr, jptr, jpair):
    """Compact per-pair tables of the time-step kernel (rebuilt with the pair list).

    ``pk`` (M, 4) int32: i, j and the rows of ``cb`` (2M, 3) that receive the pair's
    force and torque on i and on j. Particle k owns the rows ``rptr[k]:rptr[k + 1]``:
    its i-side pairs in pair order, then its j-side pairs in the order of ``jpair``
    (:func:`build_incidence`), so one pass over them sums its net force in the fixed
    order of :func:`sims.dem.kernels.gather`. ``pb`` (M, 4) int8: the integer image
    (2 columns), a flag set by the Hertz-Mindlin time step while the pair is apart and
    its rows and spring already hold the apart values (0 here: not yet written), and
    padding.
    Returns ``(pk, pb, rptr, ok)``; ``ok`` is False if an image does not fit in int8
    (the caller then keeps to very small cells' images).
    """
    m = pi.shape[0]
    n = iptr.shape[0] - 1
    pk = np.empty((m, 4), np.int32)
    pb = np.zeros((m, 4), np.int8)
    rptr = np.zeros(n + 1, np.int64)
    ok = True
    for k in range(n):
        rptr[k + 1] = rptr[k] + (iptr[k + 1] - iptr[k]) + (jptr[k + 1] - jptr[k])
    for p in range(m):
        pk[p, 0] = pi[p]
        pk[p, 1] = pj[p]
        if abs(img[p, 0]) > 127 or abs(img[p, 1]) > 127:
            ok = False
        pb[p, 0] = img[p, 0]
        pb[p, 1] = img[p, 1]
    for k in range(n):
        r = rptr[k]
        for p in range(iptr[k], iptr[k + 1]):
            pk[p, 2] = r
            r += 1
        for q in range(jptr[k], jptr[k + 1]):
            pk[jpair[q], 3] = r
            r += 1
    return pk, pb, rptr, ok
