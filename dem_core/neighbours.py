"""Neighbour search: cell list over bodies, bounding-sphere culling, Verlet list of sphere pairs.

Algorithm (linear in N at bounded density):

1. Bin the body centres into a cubic cell grid over their bounding box (counting sort, so the
   bodies of a cell are in ascending order). The cell edge is at least
   ``2 max(body_bound) + skin``, so every body pair that can touch lies in adjacent cells.
   The grid is capped at ``MAX_CELLS_PER_BODY * nb`` cells (the edge grows when the bodies
   are spread thin), which keeps memory O(N).
2. Body pairs ``a < b`` are kept when ``|x_a - x_b| < bound_a + bound_b + skin``
   (bounding-sphere culling of clump pairs). This cull is exact: any sphere pair within
   ``r_i + r_j + skin`` belongs to a body pair that passes it.
3. For each sphere i of body a and each culled neighbour body b, body b is skipped unless
   ``|x_i - x_b| < r_i + bound_b + skin`` (sphere against bounding sphere) and the distance
   from x_i to b's bounding box in b's body frame is below ``r_i + skin`` (both exact; the
   box is much tighter than the sphere for a flat, elongated seed); then
   sphere pairs ``(i, j)`` are kept when ``|x_i - x_j| < r_i + r_j + skin`` (Verlet list with
   a skin). Pairs inside one clump never appear (only ``a < b``, different bodies).

Every pass runs ``prange`` over bodies in two sweeps (count, prefix sum, fill), so each body
writes only its own slice: no races, no atomics, no floating-point reductions. (The
sphere-level search, ``method="spheres"``, scans once: it reads cell-sorted copies of the
positions, so each cell's spheres are contiguous in memory, and keeps each sphere's first
`SPHERE_SCRATCH` partners in a scratch row that the fill copies; a sphere with more is scanned
again. 1.8x faster than two scans of ``sphere_pos`` for the 32-sphere seeds' slice, same list.)
The output is therefore identical bit for bit for any thread count, and it is sorted
lexicographically by ``(i, j)`` by construction (spheres of a body are contiguous and the body
neighbours of each body are sorted), with ``i < j`` because sphere indices grow with body
index.

Rebuild criterion: the list stays valid while no sphere has moved more than ``skin / 2``
since it was built (two spheres closing head-on then close the gap by at most ``skin``).
The displacement is that of the sphere centre, so rotation of a clump counts too.

Contact history across rebuilds (freud-style sorted keys): `remap_history` carries each
row of history whose key ``(i, j)`` is in the new list and zeroes new keys, by binary search
in the old sorted keys. It works for any sorted (m, 2) int32 keys, e.g. ``(sphere, wall)``.

Periodic axial boundary (``period > 0``: z is periodic with that period, as in an axial slice
of a long drum): every distance along z is taken to the nearest image,
``dz - L floor(dz / L + 1/2)``; the cell grid spans one period in z (``floor(L / edge)`` cells,
at least one) and wraps around, each neighbour cell visited once (all of them when there are
fewer than three), with z taken modulo L, so positions need not be wrapped. The body cull and
the bounding-sphere cull test the nearest image (it passes if any image does); the box cull
tries every image within the bounding-sphere reach (a body longer than half the period can
reach a sphere through two). A sphere pair is kept when its nearest-image distance is within
reach; the period must exceed twice the largest reach ``2 r_max + skin`` (`check_period`), so
that image is the only one, and no pair is listed twice. Pairs of two spheres of one body are
never listed, across the boundary neither (a body longer than the period would touch its own
image: a rigid body cannot push itself, so that contact is ignored). The rebuild criterion uses
the nearest-image displacement, the true one (no sphere moves half a period between builds), so
wrapping a body into the period neither triggers a rebuild nor changes a key: the contact
history, keyed by sphere ids, survives the wrap.

Splitting the pair stage between threads: `pair_owners(pairs, sphere_body, nb, T)` gives each
of T owners (threads) a contiguous run of bodies, ``bodies[t]:bodies[t + 1]`` (about equal
shares of the work, each body weighing its pairs' sides plus its spheres: the owner also moves
its bodies and tests their spheres against the walls), and with them the run of pairs whose
sphere i lies in one of those bodies, ``first[t]:first[t + 1]`` (pairs are sorted by i, spheres by body). A pair whose
sphere j lies in a later owner's body is a crossing pair: ``cross`` lists them in pair order
(``cross_first[t]:cross_first[t + 1]`` are owner t's), and ``cross_body[cross_body_first[b]:
cross_body_first[b + 1]]`` are the crossing pairs (indices into ``cross``) of body b on the
sphere-j side, in pair order. The force kernel computes the crossing pairs first, then each
owner sums its bodies: crossing pairs on the j side, then its own run of pairs in order
(computing the others as it goes). Every body thus sums its pairs in increasing pair order, the
one-thread order, so the forces are the same bits for any number of threads. With one owner
there are no crossing pairs.

Signatures:

- ``build_neighbour_list(state, skin, method="bodies", period=0.0) -> NeighbourList``
  (`dem_core.state.State`, skin [m]); ``method="spheres"`` runs a plain sphere-level cell list
  (same-body pairs skipped, no body stage) that returns the identical list.
- ``NeighbourList`` fields: ``pairs`` (m, 2) int32; ``sphere_first`` (ns + 1,) int32 (pairs
  whose first sphere is i are ``sphere_first[i]:sphere_first[i + 1]``);
  ``ref_pos`` (ns, 3) sphere positions at build [m]; ``skin`` [m]; ``n_body_pairs`` (body
  pairs that passed the cull; -1 for method "spheres"); ``period`` [m] (0: not periodic).
  ``NeighbourList.needs_rebuild(sphere_pos) -> bool``.
- ``remap_history(old_pairs, old_history, new_pairs) -> new_history`` ((m, k) float64).
- Kernels for njit callers: ``_build_pairs(body_pos, body_bound, body_quat, body_box,
  body_first, sphere_pos, sphere_radius, skin, max_cells, period) -> (pairs, sphere_first,
  n_body_pairs)`` with ``body_box = _body_boxes(body_first, sphere_local, sphere_radius)``
  ((nb, 6) body-frame box lo xyz, hi xyz [m]);
  ``_build_pairs_spheres(sphere_pos, sphere_radius, sphere_body, skin, max_cells, period)
  -> (pairs, sphere_first)``;
  ``_needs_rebuild(sphere_pos, ref_pos, half_skin, period) -> bool``; in every kernel
  ``period`` is a float, 0 when not periodic (one type: one compiled version serves periodic
  and closed drums; the image arithmetic is skipped by a branch on the scalar), and
  ``kernel_period(L)`` converts a period to it;
  ``_remap_history(old_pairs, old_history, new_pairs, new_history)``;
  ``_pair_owners(pairs, sphere_body, nb, n_owners) -> (bodies, first, cross, cross_first,
  cross_body_first, cross_body)``, all int32: (T+1,), (T+1,), (c,), (T+1,), (nb+1,), (c,).
- ``pair_owners(pairs, sphere_body, n_bodies, n_owners=1) -> PairOwners`` (those arrays as
  fields; ``.arrays()`` in that order).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import jit, prange

from dem_core.config import JIT, PARALLEL_JIT
from dem_core.rigid_body import _min_image, quat_rotate_inv
from dem_core.state import State
from seedcal.errors import InputError

__all__ = ["NeighbourList", "build_neighbour_list", "remap_history", "pair_owners", "PairOwners",
           "space_order",
           "check_period", "MAX_CELLS_PER_BODY"]

# Cells per body at most: beyond this the grid would be mostly empty cells (memory and the
# prefix sum grow with the box volume, not with N).
MAX_CELLS_PER_BODY = 4


@jit(**JIT)
def _grid(body_pos, cell_min, max_cells, period):
    """Origin, inverse cell sizes (3,) and dims of a grid over the bodies' bounding box.

    With a period (> 0) the z axis is periodic: it spans one period with
    ``dims[2] = max(1, floor(period / edge))`` cells of size ``period / dims[2] >= edge``, so a
    cell's neighbours still hold every body within reach, across the boundary too.
    """
    nb = body_pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = body_pos[0, d]
        hi[d] = body_pos[0, d]
    for b in range(1, nb):
        for d in range(3):
            v = body_pos[b, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    edge = cell_min
    dims = np.empty(3, dtype=np.int64)
    while True:
        for d in range(3):
            dims[d] = int((hi[d] - lo[d]) / edge) + 1
        if period > 0.0:
            dims[2] = max(1, int(period / edge))
        if dims[0] * dims[1] * dims[2] <= max_cells:
            break
        edge *= 1.25
    inv = np.empty(3)
    inv[0] = 1.0 / edge
    inv[1] = 1.0 / edge
    inv[2] = 1.0 / edge
    if period > 0.0:
        lo[2] = 0.0
        inv[2] = dims[2] / period
    return lo, inv, dims


# The kernels below take `period` as a float: > 0 periodic z, 0 not periodic. One argument type,
# so one compiled version serves both kinds of drum (a None for "not periodic" would make Numba
# compile a second copy of every kernel, and of the force loop they inline into); the branch on
# the scalar is measured by benchmarks/bench_ab.sh with bench_engine.py --periodic both.
@jit(**JIT)
def _z_cells(cz, nz, period):
    """First z cell and number of z cells around cell cz: clipped at the ends when not
    periodic; wrapped when periodic (every cell once when there are fewer than three)."""
    if period <= 0.0:
        z0 = max(cz - 1, 0)
        return z0, min(cz + 2, nz) - z0
    if nz < 3:
        return 0, nz
    return cz - 1, 3


@jit(**JIT)
def _wrap_cell(iz, nz, period):
    if period <= 0.0:
        return iz
    if iz < 0:
        return iz + nz
    if iz >= nz:
        return iz - nz
    return iz


@jit(**JIT)
def _bin_bodies(body_pos, lo, inv, dims, period):
    """Counting sort of bodies into cells: (cell_of (nb,), cell_first (nc+1,), cell_body).

    With a period (> 0), z is taken modulo it (positions need not be wrapped)."""
    nb = body_pos.shape[0]
    nc = dims[0] * dims[1] * dims[2]
    cell_of = np.empty(nb, dtype=np.int64)
    cell_first = np.zeros(nc + 1, dtype=np.int64)
    for b in range(nb):
        cx = min(int((body_pos[b, 0] - lo[0]) * inv[0]), dims[0] - 1)
        cy = min(int((body_pos[b, 1] - lo[1]) * inv[1]), dims[1] - 1)
        z = body_pos[b, 2]
        if period > 0.0:  # (a round-off of -1e-18 still truncates to cell 0)
            z -= period * np.floor(z / period)
        cz = min(int((z - lo[2]) * inv[2]), dims[2] - 1)
        c = (cx * dims[1] + cy) * dims[2] + cz
        cell_of[b] = c
        cell_first[c + 1] += 1
    for c in range(nc):
        cell_first[c + 1] += cell_first[c]
    fill = cell_first[:-1].copy()
    cell_body = np.empty(nb, dtype=np.int64)
    for b in range(nb):  # ascending b: each cell's bodies are sorted
        c = cell_of[b]
        cell_body[fill[c]] = b
        fill[c] += 1
    return cell_of, cell_first, cell_body


@jit(**JIT)
def _scan_body(a, fill_out, out, start, body_pos, body_bound, skin, dims, cell_of,
               cell_first, cell_body, period):
    """Neighbour bodies b > a of body a; counts them, and writes them from `start` if fill_out."""
    c = cell_of[a]
    cz = c % dims[2]
    cy = (c // dims[2]) % dims[1]
    cx = c // (dims[1] * dims[2])
    z0, nzc = _z_cells(cz, dims[2], period)
    n = 0
    for ix in range(max(cx - 1, 0), min(cx + 2, dims[0])):
        for iy in range(max(cy - 1, 0), min(cy + 2, dims[1])):
            for t in range(nzc):
                iz = _wrap_cell(z0 + t, dims[2], period)
                cc = (ix * dims[1] + iy) * dims[2] + iz
                for k in range(cell_first[cc], cell_first[cc + 1]):
                    b = cell_body[k]
                    if b <= a:
                        continue
                    dx = body_pos[a, 0] - body_pos[b, 0]
                    dy = body_pos[a, 1] - body_pos[b, 1]
                    dz = _min_image(body_pos[a, 2] - body_pos[b, 2], period)
                    cut = body_bound[a] + body_bound[b] + skin
                    if dx * dx + dy * dy + dz * dz < cut * cut:
                        if fill_out:
                            out[start + n] = b
                        n += 1
    if fill_out:  # insertion sort of the (short) neighbour list: sorted, deterministic output
        for p in range(start + 1, start + n):
            v = out[p]
            q = p - 1
            while q >= start and out[q] > v:
                out[q + 1] = out[q]
                q -= 1
            out[q + 1] = v
    return n


@jit(**PARALLEL_JIT)
def _body_neighbours(body_pos, body_bound, skin, lo, inv, dims, period):
    nb = body_pos.shape[0]
    cell_of, cell_first, cell_body = _bin_bodies(body_pos, lo, inv, dims, period)
    count = np.zeros(nb + 1, dtype=np.int64)
    dummy = np.empty(0, dtype=np.int64)
    for a in prange(nb):
        count[a + 1] = _scan_body(a, False, dummy, 0, body_pos, body_bound, skin, dims,
                                  cell_of, cell_first, cell_body, period)
    for a in range(nb):
        count[a + 1] += count[a]
    nbr = np.empty(count[nb], dtype=np.int64)
    for a in prange(nb):
        _scan_body(a, True, nbr, count[a], body_pos, body_bound, skin, dims, cell_of,
                   cell_first, cell_body, period)
    return count, nbr


@jit(**JIT)
def _body_boxes(body_first, sphere_local, sphere_radius):
    """(nb, 6) body-frame bounding boxes of the bodies' spheres: lo x, y, z, hi x, y, z [m]."""
    nb = body_first.shape[0] - 1
    box = np.empty((nb, 6))
    for b in range(nb):
        for d in range(3):
            box[b, d] = np.inf
            box[b, 3 + d] = -np.inf
        for s in range(body_first[b], body_first[b + 1]):
            for d in range(3):
                box[b, d] = min(box[b, d], sphere_local[s, d] - sphere_radius[s])
                box[b, 3 + d] = max(box[b, 3 + d], sphere_local[s, d] + sphere_radius[s])
    return box


@jit(inline="always", **JIT)
def _box_gap2(b, body_quat, body_box, dx, dy, dz):
    """Squared distance from the point (dx, dy, dz) (relative to b's centre, world frame) to
    body b's body-frame bounding box [m^2]."""
    px, py, pz = quat_rotate_inv(body_quat[b, 0], body_quat[b, 1], body_quat[b, 2],
                                 body_quat[b, 3], dx, dy, dz)
    ex = max(body_box[b, 0] - px, 0.0, px - body_box[b, 3])
    ey = max(body_box[b, 1] - py, 0.0, py - body_box[b, 4])
    ez = max(body_box[b, 2] - pz, 0.0, pz - body_box[b, 5])
    return ex * ex + ey * ey + ez * ez


@jit(**JIT)
def _box_hit_periodic(b, body_quat, body_box, dx, dy, dz, cut, cut_box, period):
    """Does some image of body b (b's centre at -(dx, dy, dz + m period) from the sphere) pass
    both the bounding-sphere test (reach `cut`) and the box test (reach `cut_box`)? A body
    longer than half the period can reach a sphere through two images."""
    kmax = int(cut / period) + 1
    for m in range(-kmax, kmax + 1):
        dzm = dz + m * period
        if dx * dx + dy * dy + dzm * dzm >= cut * cut:
            continue
        if _box_gap2(b, body_quat, body_box, dx, dy, dzm) < cut_box * cut_box:
            return True
    return False


@jit(**JIT)
def _scan_spheres(i, a, fill_out, pairs, start, nbr_first, nbr, body_first, body_pos,
                  body_bound, body_quat, body_box, sphere_pos, sphere_radius, skin, period):
    n = 0
    for k in range(nbr_first[a], nbr_first[a + 1]):
        b = nbr[k]
        # second cull: sphere i against body b's bounding sphere (exact, as for body pairs;
        # periodic: against b's nearest image, which passes if any image does)
        dx = sphere_pos[i, 0] - body_pos[b, 0]
        dy = sphere_pos[i, 1] - body_pos[b, 1]
        dz = _min_image(sphere_pos[i, 2] - body_pos[b, 2], period)
        cut = sphere_radius[i] + body_bound[b] + skin
        if dx * dx + dy * dy + dz * dz >= cut * cut:
            continue
        # third cull: against b's body-frame bounding box (exact; much tighter than the
        # bounding sphere for a flat, elongated seed; pointless for a one-sphere body)
        if body_first[b + 1] - body_first[b] > 1:
            cut_box = sphere_radius[i] + skin
            if period <= 0.0:
                if _box_gap2(b, body_quat, body_box, dx, dy, dz) >= cut_box * cut_box:
                    continue
            elif not _box_hit_periodic(b, body_quat, body_box, dx, dy, dz, cut, cut_box, period):
                continue
        for j in range(body_first[b], body_first[b + 1]):
            dx = sphere_pos[i, 0] - sphere_pos[j, 0]
            dy = sphere_pos[i, 1] - sphere_pos[j, 1]
            dz = _min_image(sphere_pos[i, 2] - sphere_pos[j, 2], period)
            cut = sphere_radius[i] + sphere_radius[j] + skin
            if dx * dx + dy * dy + dz * dz < cut * cut:
                if fill_out:
                    pairs[start + n, 0] = i
                    pairs[start + n, 1] = j
                n += 1
    return n


@jit(**PARALLEL_JIT)
def _build_pairs(body_pos, body_bound, body_quat, body_box, body_first, sphere_pos,
                 sphere_radius, skin, max_cells, period):
    nb = body_pos.shape[0]
    ns = sphere_pos.shape[0]
    sphere_first = np.zeros(ns + 1, dtype=np.int32)
    if nb < 2:
        return np.empty((0, 2), dtype=np.int32), sphere_first, 0
    max_bound = 0.0
    for b in range(nb):
        max_bound = max(max_bound, body_bound[b])
    lo, inv, dims = _grid(body_pos, 2.0 * max_bound + skin, max_cells, period)
    nbr_first, nbr = _body_neighbours(body_pos, body_bound, skin, lo, inv, dims, period)
    count = np.zeros(ns + 1, dtype=np.int64)
    dummy = np.empty((0, 2), dtype=np.int32)
    for a in prange(nb):
        for i in range(body_first[a], body_first[a + 1]):
            count[i + 1] = _scan_spheres(i, a, False, dummy, 0, nbr_first, nbr, body_first,
                                         body_pos, body_bound, body_quat, body_box,
                                         sphere_pos, sphere_radius, skin, period)
    for i in range(ns):
        count[i + 1] += count[i]
    pairs = np.empty((count[ns], 2), dtype=np.int32)
    for a in prange(nb):
        for i in range(body_first[a], body_first[a + 1]):
            _scan_spheres(i, a, True, pairs, count[i], nbr_first, nbr, body_first,
                          body_pos, body_bound, body_quat, body_box, sphere_pos,
                          sphere_radius, skin, period)
    for i in range(ns + 1):
        sphere_first[i] = count[i]
    return pairs, sphere_first, nbr.shape[0]


# Partners a sphere keeps in its scratch row during the one scan of `_build_pairs_spheres` (j > i
# only, other bodies: a 4 mm sphere in a bed has about 6, a seed's sphere fewer); a sphere with
# more is scanned again when the list is filled.
SPHERE_SCRATCH = 24


@jit(inline="always", **JIT)
def _cell_gap(u, c, k, edge):
    """Distance along one axis from coordinate u (from the grid's origin, in cell c) to cell k,
    less a margin of 1e-9 cell for the binning's round-off (so never more than the truth)."""
    if k < c:
        return max(0.0, u - (k + 1) * edge - 1e-9 * edge)
    if k > c:
        return max(0.0, k * edge - u - 1e-9 * edge)
    return 0.0


@jit(**JIT)
def _scan_sorted_cells(i, xi, yi, zi, ri, bi, out, n_max, xs, ys, zs, rs, bs, ids, cell, skin, dims,
                       cell_first, period, lo, inv, max_r):
    """Partners j > i (other bodies) of sphere i (at xi, yi, zi, radius ri, body bi), from the
    27 cells around its `cell`: counts them all and writes the first `n_max` into `out`, in
    scan order. Reads the cell-sorted copies
    (``xs[k]`` is the x of sphere ``ids[k]``, the k-th in cell order): each cell's spheres are
    contiguous, so the scan reads memory in runs; the arithmetic is that of reading
    ``sphere_pos`` (the same bits, the same pairs). A neighbour cell farther from the sphere
    than its largest cut-off, ri + max_r + skin, is not read (a small sphere next to cells
    sized for the largest one reaches few of them); along a periodic z every cell is read."""
    cz = cell % dims[2]
    cy = (cell // dims[2]) % dims[1]
    cx = cell // (dims[1] * dims[2])
    z0, nzc = _z_cells(cz, dims[2], period)
    reach = ri + max_r + skin
    reach2 = reach * reach
    ux = xi - lo[0]
    uy = yi - lo[1]
    uz = zi - lo[2]
    ex = 1.0 / inv[0]
    ey = 1.0 / inv[1]
    ez = 1.0 / inv[2]
    n = 0
    for ix in range(max(cx - 1, 0), min(cx + 2, dims[0])):
        gx = _cell_gap(ux, cx, ix, ex)
        for iy in range(max(cy - 1, 0), min(cy + 2, dims[1])):
            gy = _cell_gap(uy, cy, iy, ey)
            gxy = gx * gx + gy * gy
            if gxy >= reach2:
                continue
            for t in range(nzc):
                if period <= 0.0:
                    gz = _cell_gap(uz, cz, z0 + t, ez)
                    if gxy + gz * gz >= reach2:
                        continue
                iz = _wrap_cell(z0 + t, dims[2], period)
                cc = (ix * dims[1] + iy) * dims[2] + iz
                for k in range(cell_first[cc], cell_first[cc + 1]):
                    j = ids[k]
                    if j <= i or bs[k] == bi:
                        continue
                    dx = xi - xs[k]
                    dy = yi - ys[k]
                    dz = _min_image(zi - zs[k], period)
                    cut = ri + rs[k] + skin
                    if dx * dx + dy * dy + dz * dz < cut * cut:
                        if n < n_max:
                            out[n] = j
                        n += 1
    return n


@jit(**PARALLEL_JIT)
def _build_pairs_spheres(sphere_pos, sphere_radius, sphere_body, skin, max_cells, period):
    """Sphere-level cell list (no body stage): same output as `_build_pairs`.

    One scan per sphere over cell-sorted copies of the positions, radii and bodies, its
    partners kept in a scratch row (`SPHERE_SCRATCH`); the prefix sum then places each
    sphere's run, copied from the scratch (or scanned again when it overflowed) and sorted."""
    ns = sphere_pos.shape[0]
    sphere_first = np.zeros(ns + 1, dtype=np.int32)
    if ns < 2:
        return np.empty((0, 2), dtype=np.int32), sphere_first
    max_r = 0.0
    for s in range(ns):
        max_r = max(max_r, sphere_radius[s])
    lo, inv, dims = _grid(sphere_pos, 2.0 * max_r + skin, max_cells, period)
    cell_of, cell_first, cell_sphere = _bin_bodies(sphere_pos, lo, inv, dims, period)
    xs = np.empty(ns)
    ys = np.empty(ns)
    zs = np.empty(ns)
    rs = np.empty(ns)
    bs = np.empty(ns, dtype=sphere_body.dtype)
    for k in prange(ns):
        s = cell_sphere[k]
        xs[k] = sphere_pos[s, 0]
        ys[k] = sphere_pos[s, 1]
        zs[k] = sphere_pos[s, 2]
        rs[k] = sphere_radius[s]
        bs[k] = sphere_body[s]
    scratch = np.empty((ns, SPHERE_SCRATCH), dtype=np.int32)
    count = np.zeros(ns + 1, dtype=np.int64)
    for i in prange(ns):
        count[i + 1] = _scan_sorted_cells(i, sphere_pos[i, 0], sphere_pos[i, 1], sphere_pos[i, 2],
                                          sphere_radius[i], sphere_body[i], scratch[i], SPHERE_SCRATCH,
                                          xs, ys, zs, rs, bs, cell_sphere, cell_of[i], skin, dims,
                                          cell_first, period, lo, inv, max_r)
    for i in range(ns):
        count[i + 1] += count[i]
    pairs = np.empty((count[ns], 2), dtype=np.int32)
    for i in prange(ns):
        start = count[i]
        n = count[i + 1] - start
        if n > SPHERE_SCRATCH:
            row = np.empty(n, dtype=np.int32)
            _scan_sorted_cells(i, sphere_pos[i, 0], sphere_pos[i, 1], sphere_pos[i, 2],
                               sphere_radius[i], sphere_body[i], row, n, xs, ys, zs, rs, bs,
                               cell_sphere, cell_of[i], skin, dims, cell_first, period, lo, inv, max_r)
        else:
            row = scratch[i]
        for p in range(n):  # insertion sort on j: sorted, deterministic output
            v = row[p]
            q = start + p - 1
            while q >= start and pairs[q, 1] > v:
                pairs[q + 1, 1] = pairs[q, 1]
                q -= 1
            pairs[q + 1, 1] = v
            pairs[start + p, 0] = i
    for i in range(ns + 1):
        sphere_first[i] = count[i]
    return pairs, sphere_first


@jit(**JIT)
def _needs_rebuild(sphere_pos, ref_pos, half_skin, period):
    # periodic: the displacement to the nearest image is the true (unwrapped) displacement,
    # since no sphere moves half a period between two checks (the period exceeds 4 skins)
    # (period: a float, 0 not periodic, as for the build kernels)
    lim = half_skin * half_skin
    for s in range(sphere_pos.shape[0]):
        dx = sphere_pos[s, 0] - ref_pos[s, 0]
        dy = sphere_pos[s, 1] - ref_pos[s, 1]
        dz = _min_image(sphere_pos[s, 2] - ref_pos[s, 2], period)
        if dx * dx + dy * dy + dz * dz > lim:
            return True
    return False


@jit(**JIT)
def _find_key(keys, k0, k1):
    """Index of row (k0, k1) in lexicographically sorted keys, or -1."""
    lo = 0
    hi = keys.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        a = keys[mid, 0]
        if a < k0 or (a == k0 and keys[mid, 1] < k1):
            lo = mid + 1
        else:
            hi = mid
    if lo < keys.shape[0] and keys[lo, 0] == k0 and keys[lo, 1] == k1:
        return lo
    return -1


@jit(**PARALLEL_JIT)
def _remap_history(old_pairs, old_history, new_pairs, new_history):
    width = new_history.shape[1]
    for p in prange(new_pairs.shape[0]):
        q = _find_key(old_pairs, new_pairs[p, 0], new_pairs[p, 1])
        if q >= 0:
            for c in range(width):
                new_history[p, c] = old_history[q, c]
        else:
            for c in range(width):
                new_history[p, c] = 0.0


@jit(**JIT)
def _pair_owners(pairs, sphere_body, nb, n_owners):
    m = pairs.shape[0]
    # each body's work: its pairs (both sides) and its spheres (the owner moves them and tests
    # them against the walls: without it a bed with few contacts, a fill's rain, would fall to one
    # owner), and its running sum: the owners' share of the work
    count = np.zeros(nb + 1, dtype=np.int64)
    for p in range(m):
        count[sphere_body[pairs[p, 0]] + 1] += 1
        count[sphere_body[pairs[p, 1]] + 1] += 1
    for i in range(sphere_body.shape[0]):
        count[sphere_body[i] + 1] += 1
    for b in range(nb):
        count[b + 1] += count[b]
    bodies = np.empty(n_owners + 1, dtype=np.int32)
    bodies[0] = 0
    b = 0
    for t in range(1, n_owners):
        # the first body at which t / n_owners of the work is done
        while b < nb and count[b] * n_owners < t * count[nb]:
            b += 1
        bodies[t] = b
    bodies[n_owners] = nb
    owner = np.empty(nb, dtype=np.int32)
    for t in range(n_owners):
        for b in range(bodies[t], bodies[t + 1]):
            owner[b] = t
    # owner t's pairs: those whose sphere i is in one of its bodies (pairs are sorted by i and
    # spheres by body, so they are a contiguous run); a crossing pair's sphere j is in a body of a
    # later owner
    first = np.empty(n_owners + 1, dtype=np.int32)
    cross_first = np.empty(n_owners + 1, dtype=np.int32)
    n_cross = 0
    t = 0
    first[0] = 0
    cross_first[0] = 0
    per_body = np.zeros(nb + 1, dtype=np.int32)
    for p in range(m):
        ti = owner[sphere_body[pairs[p, 0]]]
        while t < ti:
            t += 1
            first[t] = p
            cross_first[t] = n_cross
        bj = sphere_body[pairs[p, 1]]
        if owner[bj] != ti:
            n_cross += 1
            per_body[bj + 1] += 1
    while t < n_owners:
        t += 1
        first[t] = m
        cross_first[t] = n_cross
    cross = np.empty(n_cross, dtype=np.int32)
    for b in range(nb):
        per_body[b + 1] += per_body[b]
    fill = per_body[:-1].copy()
    cross_body = np.empty(n_cross, dtype=np.int32)
    c = 0
    for p in range(m):   # ascending p: each body's crossing pairs in pair order
        bj = sphere_body[pairs[p, 1]]
        if owner[bj] != owner[sphere_body[pairs[p, 0]]]:
            cross[c] = p
            cross_body[fill[bj]] = c
            fill[bj] += 1
            c += 1
    return bodies, first, cross, cross_first, per_body, cross_body


@dataclass(frozen=True)
class PairOwners:
    """Who sums what in the force kernel's pair stage (`pair_owners`; the module docstring)."""

    bodies: np.ndarray
    first: np.ndarray
    cross: np.ndarray
    cross_first: np.ndarray
    cross_body_first: np.ndarray
    cross_body: np.ndarray

    @property
    def n_owners(self) -> int:
        return int(self.bodies.shape[0] - 1)

    def arrays(self):
        """The six arrays, in the force kernel's argument order."""
        return (self.bodies, self.first, self.cross, self.cross_first, self.cross_body_first,
                self.cross_body)


@dataclass(frozen=True)
class NeighbourList:
    """A Verlet list of sphere pairs in different bodies (fields in the module docstring)."""

    pairs: np.ndarray
    sphere_first: np.ndarray
    ref_pos: np.ndarray
    skin: float
    n_body_pairs: int
    period: float = 0.0

    @property
    def n_pairs(self) -> int:
        return int(self.pairs.shape[0])

    def needs_rebuild(self, sphere_pos) -> bool:
        """True when some sphere moved more than skin/2 since the build."""
        pos = np.ascontiguousarray(sphere_pos, dtype=np.float64)
        if pos.shape != self.ref_pos.shape:
            raise InputError(f"sphere_pos: shape {pos.shape}, expected {self.ref_pos.shape}")
        return bool(_needs_rebuild(pos, self.ref_pos, 0.5 * self.skin, kernel_period(self.period)))

    def to_dict(self) -> dict:
        return {"n_pairs": self.n_pairs, "n_body_pairs": self.n_body_pairs,
                "skin_m": self.skin, "period_m": self.period}


def kernel_period(period: float):
    """The kernels' form of a period [m]: a float, 0.0 when not periodic (one argument type, so
    one compiled version of each kernel serves periodic and closed drums)."""
    return float(period) if period > 0 else 0.0


def check_period(period, state: State, skin: float, name: str = "period") -> float:
    """Validate an axial period [m] (0: not periodic) against the largest pair cut-off.

    The nearest image is the only one within reach of a sphere pair when the period exceeds
    twice the largest cut-off ``2 r_max + skin``; a shorter period is refused (InputError).
    """
    if isinstance(period, bool):
        raise InputError(f"{name}: {period!r} is not a length [m]")
    try:
        L = float(period)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {period!r} is not a length [m]") from None
    if not np.isfinite(L) or L < 0:
        raise InputError(f"{name}: must be a finite length >= 0 [m] (0: not periodic), got {period!r}")
    if L > 0 and state.n_spheres:
        need = 2.0 * (2.0 * float(state.sphere_radius.max()) + skin)
        if L <= need:
            raise InputError(f"{name}: a period of {L:g} m is too short for spheres of radius "
                             f"{float(state.sphere_radius.max()):g} m and a skin of {skin:g} m: it "
                             f"must exceed 2 (2 r_max + skin) = {need:g} m (one image per pair)")
    return L


def build_neighbour_list(state: State, skin: float, method: str = "bodies",
                         period: float = 0.0) -> NeighbourList:
    """Verlet list of the sphere pairs of different bodies within r_i + r_j + skin.

    Parameters
    ----------
    state : dem_core.state.State (its ``sphere_pos`` must be current)
    skin : float, Verlet skin [m] (>= 0); rebuild when a sphere has moved skin/2.
    method : "bodies" (cell list over bodies, bounding-sphere culling, then sphere pairs) or
        "spheres" (cell list over spheres directly, same-body pairs skipped). Both give the
        identical sorted list; "spheres" is faster for elongated many-sphere clumps, whose
        bounding spheres are loose (benchmarks/bench_neighbours.py).
    period : float, axial period [m] along z (0: not periodic); distances are taken to the
        nearest image, so pairs across the boundary are found; positions need not be wrapped.
        Must exceed 2 (2 r_max + skin) (`check_period`).
    """
    if method not in ("bodies", "spheres"):
        raise InputError(f"method: expected 'bodies' or 'spheres', got {method!r}")
    if not isinstance(state, State):
        raise InputError("state: expected a dem_core.state.State")
    skin = float(skin)
    if not np.isfinite(skin) or skin < 0:
        raise InputError(f"skin: must be a finite length >= 0 [m], got {skin!r}")
    period = check_period(period, state, skin)
    bad = ~np.isfinite(state.sphere_pos).all(axis=1)
    if bad.any():
        s = int(np.argmax(bad))
        raise InputError(f"body {int(state.sphere_body[s])}: sphere {s} position is not finite")
    bad = ~np.isfinite(state.body_pos).all(axis=1)
    if bad.any():
        raise InputError(f"body {int(np.argmax(bad))}: position is not finite")
    nb = state.n_bodies
    if method == "bodies":
        box = _body_boxes(state.body_first, state.sphere_local, state.sphere_radius)
        pairs, sphere_first, n_body_pairs = _build_pairs(
            state.body_pos, state.body_bound, state.body_quat, box, state.body_first,
            state.sphere_pos, state.sphere_radius, skin, max(1, MAX_CELLS_PER_BODY * nb),
            kernel_period(period))
    else:
        pairs, sphere_first = _build_pairs_spheres(
            state.sphere_pos, state.sphere_radius, state.sphere_body, skin,
            max(1, MAX_CELLS_PER_BODY * state.n_spheres), kernel_period(period))
        n_body_pairs = -1  # no body stage
    return NeighbourList(pairs, sphere_first, state.sphere_pos.copy(),
                         skin, int(n_body_pairs), period)


def _keys(name, a):
    a = np.ascontiguousarray(a)
    if a.ndim != 2 or a.shape[1] != 2 or not np.issubdtype(a.dtype, np.integer):
        raise InputError(f"{name}: expected an (m, 2) integer array of sorted keys")
    a = a.astype(np.int32, copy=False)
    if a.shape[0] > 1:
        d0 = np.diff(a[:, 0].astype(np.int64))
        d1 = np.diff(a[:, 1].astype(np.int64))
        if np.any((d0 < 0) | ((d0 == 0) & (d1 <= 0))):
            raise InputError(f"{name}: keys must be sorted lexicographically and unique")
    return a


def remap_history(old_pairs, old_history, new_pairs) -> np.ndarray:
    """History rows of `old_pairs` carried to `new_pairs` (zeros for new keys), (m_new, k)."""
    old_pairs = _keys("old_pairs", old_pairs)
    new_pairs = _keys("new_pairs", new_pairs)
    old_history = np.ascontiguousarray(old_history, dtype=np.float64)
    if old_history.ndim != 2 or old_history.shape[0] != old_pairs.shape[0]:
        raise InputError(f"old_history: shape {old_history.shape}, expected "
                         f"({old_pairs.shape[0]}, k)")
    new_history = np.empty((new_pairs.shape[0], old_history.shape[1]))
    _remap_history(old_pairs, old_history, new_pairs, new_history)
    return new_history


def pair_owners(pairs, sphere_body, n_bodies, n_owners=1) -> PairOwners:
    """Split the pair stage between `n_owners` threads (fields in the module docstring)."""
    pairs = _keys("pairs", pairs)
    sphere_body = np.ascontiguousarray(sphere_body, dtype=np.int32)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= sphere_body.shape[0]):
        raise InputError("pairs: sphere index out of range")
    if sphere_body.size > 1 and np.any(np.diff(sphere_body) < 0):
        raise InputError("sphere_body: spheres must be ordered by body")
    n_owners = int(n_owners)
    if n_owners < 1:
        raise InputError(f"n_owners: must be >= 1, got {n_owners}")
    return PairOwners(*_pair_owners(pairs, sphere_body, int(n_bodies), n_owners))


def space_order(state, cell=None) -> np.ndarray:
    """The bodies in the order of a walk through a grid of cells of edge `cell` [m] (default:
    the largest bounding diameter): x fastest, then y, then z (the drum's axis) slowest.

    As LIGGGHTS's atom sort: numbered this way (`dem_core.engine.Engine.renumber`), bodies
    close in space are close in memory, so the force loop reads cached rows, and the threads'
    runs of bodies (`pair_owners`) are slabs across the axis that few pairs cross. Ties keep
    their order, so the result is deterministic.
    """
    if not isinstance(state, State):
        raise InputError("state: expected a dem_core.state.State")
    if state.n_bodies == 0:
        return np.zeros(0, dtype=np.int64)
    edge = 2.0 * float(state.body_bound.max()) if cell is None else float(cell)
    if not np.isfinite(edge) or edge <= 0:
        raise InputError(f"cell: must be a length > 0 [m], got {cell!r}")
    pos = state.body_pos
    if not np.isfinite(pos).all():
        raise InputError(f"body {int(np.argmax(~np.isfinite(pos).all(axis=1)))}: position is not finite")
    c = np.floor((pos - pos.min(axis=0)) / edge).astype(np.int64)
    return np.lexsort((c[:, 0], c[:, 1], c[:, 2]))

