"""Checkpoints: a run's state at a step, written atomically into ``out_dir/checkpoint.npz``
(`CHECKPOINT_NAME`) and restored into a freshly built engine, and the parts of a resumed run
(the step each started from, when, and its code's commit)."""
from __future__ import annotations

import numpy as np

__all__ = ["CHECKPOINT_NAME"]
CHECKPOINT_NAME = "checkpoint.npz"
_CHECKPOINT_VERSION = 1


def _save_checkpoint(path, engine, run, cfg_hash, engine_wall_s=None, phase="turning"):
    """The run's state at `engine`'s step, atomically; engine_wall_s: the engine's wall time up to
    here [s] (default ``run["engine_wall_s"]``, which the fill and the turning add to only when
    they end); phase: "filling" (the bed not yet settled, trimmed or measured) or "turning" (from
    the settled bed on)."""
    from seedcal.atomic import atomic_path
    from seedcal.jsonio import dumps
    st = engine.state
    arrays = {f"state_{k}": v for k, v in st.arrays().items()}
    arrays.update(pairs=engine.pairs, pair_history=engine.pair_history,
                  wall_history=engine.wall_history, force=engine.force, torque=engine.torque,
                  wall_point=engine.walls.point, wall_normal=engine.walls.normal,
                  wall_omega=engine.walls.omega, step=np.array(engine.step),
                  frames=np.asarray(run["frames"], dtype=float).reshape(-1, 8),
                  overlap=np.array([run["ov_sum"], run["ov_n"], run["ov_max"]]),
                  engine_wall_s=np.array(run["engine_wall_s"] if engine_wall_s is None else engine_wall_s))
    meta = {"version": _CHECKPOINT_VERSION, "config_hash": cfg_hash, "turn_step0": run["turn_step0"],
            "dt_s": engine.dt_s,
            "phase": phase, "bed": None if run["bed"] is None else run["bed"].to_dict(),
            "frame_errors": run["frame_errors"],
            "dumped": sorted(run["dumped"]), "sphere_steps_before_trim": run.get("sphere_steps_before_trim", 0),
            "parts": run["parts"]}
    arrays["meta"] = np.frombuffer(dumps(meta).encode("utf-8"), dtype=np.uint8)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)


def _parts(loaded, dt):
    """The run's parts so far, this process's last: the step and time it started from, when
    (UTC), and the code it ran (`seedcal.provenance.source_commit`). A resumed run continues
    the uninterrupted trajectory bit for bit only where every part ran the same code."""
    from datetime import datetime, timezone
    from seedcal import __version__
    from seedcal.provenance import source_commit
    earlier, step = [], 0
    if loaded is not None:
        arrays, meta = loaded
        step = int(arrays["step"])
        # (a checkpoint from before the parts were recorded: what ran before it is not known)
        earlier = list(meta.get("parts") or [{"from_step": 0, "from_t_s": 0.0, "started_utc": None,
                                               "seedcal_version": None, "commit": None}])
    return earlier + [{"from_step": step, "from_t_s": step * dt,
                       "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                       "seedcal_version": __version__, "commit": source_commit()}]


def _parts_note(parts):
    """A note where a run's parts may have run different code (None where they cannot have)."""
    commits = [p["commit"] for p in parts]
    if len(parts) < 2 or (len(set(commits)) == 1 and None not in commits
                          and not commits[0].endswith("+dirty")):
        return None
    known = ", ".join(f"t = {p['from_t_s']:.4g} s: {(p['commit'] or 'unrecorded')[:12]}"
                      + ("+dirty" if (p["commit"] or "").endswith("+dirty") else "") for p in parts)
    return (f"run in {len(parts)} parts whose code may differ ({known}; params.parts): a resumed "
            f"run is the uninterrupted one bit for bit only where every part ran the same code")


def _load_checkpoint(path, cfg_hash):
    import json
    try:
        z = np.load(path)
        meta = json.loads(bytes(z["meta"]).decode("utf-8"))
    except Exception as exc:  # a damaged checkpoint is not resumed, and the user is told
        return None, f"checkpoint {path} could not be read ({type(exc).__name__}): started afresh"
    if meta.get("version") != _CHECKPOINT_VERSION or meta.get("config_hash") != cfg_hash:
        return None, (f"checkpoint {path} belongs to another configuration (hash "
                      f"{meta.get('config_hash')}): started afresh")
    return ({k: z[k] for k in z.files if k != "meta"}, meta), None


def _restore(engine, arrays):
    """Put a checkpoint's dynamic state into a freshly built engine (same configuration)."""
    st = engine.state
    for k in ("body_pos", "body_vel", "body_quat", "body_angvel", "sphere_pos"):
        getattr(st, k)[...] = arrays[f"state_{k}"]
    engine.walls.point[...] = arrays["wall_point"]
    engine.walls.normal[...] = arrays["wall_normal"]
    engine.walls.omega[...] = arrays["wall_omega"]
    engine.wall_history[...] = arrays["wall_history"]
    engine.pairs = np.ascontiguousarray(arrays["pairs"], dtype=np.int32)
    engine.pair_history = np.ascontiguousarray(arrays["pair_history"])
    engine._rebuild()          # the list at the restored positions, springs carried by key
    engine.force[...] = arrays["force"]
    engine.torque[...] = arrays["torque"]
    engine.step = int(arrays["step"])
    engine.time_s = engine.step * engine.dt_s
