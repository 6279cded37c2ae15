"""Slow, obviously correct twin of dem_core.neighbours: the O(N^2) sphere-pair search.

Every pair of spheres (i < j) in different bodies is tested against r_i + r_j + skin; the
result is sorted lexicographically with NumPy. No cells, no culling, no threads. With a period
L along z, the distance is the smallest over the images j + k L e_z, k = -2..2 (written out,
not the kernel's floor formula).
"""
import numpy as np


def image_distances(sphere_pos, i, period):
    """|x_j - x_i| for j > i, the smallest over the periodic images k = -2..2 when period > 0."""
    d = sphere_pos[i + 1:] - sphere_pos[i]
    if not period:
        return np.linalg.norm(d, axis=1)
    shifts = np.array([[0.0, 0.0, k * period] for k in range(-2, 3)])
    return np.min([np.linalg.norm(d + s, axis=1) for s in shifts], axis=0)


def naive_pairs(sphere_pos, sphere_radius, sphere_body, skin, period=0.0):
    """(m, 2) int32 sorted pairs (i < j, different bodies) with |x_i - x_j| < r_i + r_j + skin
    (the nearest periodic image when period > 0)."""
    out = []
    ns = sphere_pos.shape[0]
    for i in range(ns - 1):
        d = image_distances(sphere_pos, i, period)
        j = np.nonzero((d < sphere_radius[i] + sphere_radius[i + 1:] + skin)
                       & (sphere_body[i + 1:] != sphere_body[i]))[0] + i + 1
        out.extend((i, int(k)) for k in j)
    pairs = np.array(sorted(out), dtype=np.int32).reshape(-1, 2)
    return pairs


def naive_pair_owners(pairs, sphere_body, n_bodies, bodies):
    """For owners of the body runs bodies[t]:bodies[t + 1], by plain loops: each owner's first
    pair (the first whose sphere i is in its bodies), the crossing pairs (sphere j in another
    owner's body) in pair order, each owner's first crossing pair, and each body's crossing
    pairs on its sphere-j side (as pair indices, in pair order)."""
    owner = {b: t for t in range(len(bodies) - 1) for b in range(bodies[t], bodies[t + 1])}
    owner_of_pair = [owner[int(sphere_body[i])] for i, _ in pairs]
    n_owners = len(bodies) - 1
    first = [next((p for p, t in enumerate(owner_of_pair) if t >= u), len(pairs))
             for u in range(n_owners)] + [len(pairs)]
    cross = [p for p, (i, j) in enumerate(pairs) if owner[int(sphere_body[j])] != owner_of_pair[p]]
    cross_first = [sum(1 for p in cross if owner_of_pair[p] < u) for u in range(n_owners + 1)]
    cross_of_body = [[p for p in cross if sphere_body[pairs[p][1]] == b] for b in range(n_bodies)]
    return {"first": first, "cross": cross, "cross_first": cross_first,
            "cross_of_body": cross_of_body}


def naive_remap(old_pairs, old_history, new_pairs):
    """Carry history by a Python dict keyed on (i, j); zeros for new keys."""
    table = {(int(i), int(j)): old_history[k] for k, (i, j) in enumerate(old_pairs)}
    out = np.zeros((len(new_pairs), old_history.shape[1]))
    for k, (i, j) in enumerate(new_pairs):
        if (int(i), int(j)) in table:
            out[k] = table[(int(i), int(j))]
    return out
