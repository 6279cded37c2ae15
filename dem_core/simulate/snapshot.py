"""Snapshots: the cross-section of the bed at a moment (spheres coloured by speed, the fitted
surface line and angle), as data and drawn into a PNG."""
from __future__ import annotations

import numpy as np

from dem_core.simulate.bed import _dump_positions, _sphere_velocities


def _snapshot_data(engine, drum, fit_res, t):
    st = engine.state
    v = _sphere_velocities(st)
    return {"h": st.sphere_pos[:, 0].copy(), "u": st.sphere_pos[:, 1].copy(),
            "z": _dump_positions(st, drum)[:, 2], "r": st.sphere_radius.copy(),
            "speed": np.linalg.norm(v, axis=1), "t": t,
            "slope": None if fit_res is None else fit_res.fit.slope,
            "intercept": None if fit_res is None else fit_res.fit.intercept,
            "fit_range": None if fit_res is None else tuple(fit_res.fit.fit_range),
            "angle": None if fit_res is None else fit_res.angle_deg, "R": drum.radius}


def _draw_snapshot(path, snap, title):
    # a bare Figure: no pyplot, so no backend is switched (a notebook keeps its own)
    from matplotlib.collections import EllipseCollection
    from matplotlib.figure import Figure
    from seedcal.atomic import atomic_path
    fig = Figure(figsize=(5.2, 4.6), dpi=110)
    ax = fig.add_subplot(111)
    order = np.argsort(snap["z"])  # back to front: the front layer is drawn on top
    d = 2 * snap["r"][order]
    col = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=np.column_stack(
        [snap["h"][order], snap["u"][order]]), offset_transform=ax.transData, cmap="viridis",
        edgecolors="none")
    col.set_array(snap["speed"][order])
    ax.add_collection(col)
    fig.colorbar(col, ax=ax, label="speed [m/s]")
    R = snap["R"]
    a = np.linspace(0, 2 * np.pi, 400)
    ax.plot(R * np.cos(a), R * np.sin(a), color="k", lw=1)
    if snap["slope"] is not None:
        h0, h1 = snap["fit_range"]
        hh = np.array([h0, h1])
        ax.plot(hh, snap["slope"] * hh + snap["intercept"], color="tab:red", lw=2)
        title += f": {snap['angle']:.1f} deg"
    ax.set_aspect("equal")
    ax.set_xlim(-1.05 * R, 1.05 * R)
    ax.set_ylim(-1.05 * R, 1.05 * R)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title} (t = {snap['t']:.2f} s)", fontsize=9)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fig.savefig(fh, format="png")
