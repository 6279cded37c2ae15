"""What `simulate_drum` returns (`DrumResult`) and raises when asked to stop (`Stopped`)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from seedcal.results import SummaryMixin

__all__ = ["DrumResult", "Stopped"]


class Stopped(KeyboardInterrupt):
    """`simulate_drum` stopped on request (its `stop` was set): `checkpoint` is the checkpoint it
    wrote at the step it stopped on (None when it writes none), `time_s` that step's time."""

    def __init__(self, message, checkpoint=None, time_s=None):
        super().__init__(message)
        self.checkpoint, self.time_s = checkpoint, time_s


@dataclass(frozen=True, eq=False)
class DrumResult(SummaryMixin):
    """The result of one drum simulation (fields of `seedcal simulate --json`, DESIGN.md).

    Attributes
    ----------
    angle_deg : float
        Dynamic angle of repose [deg]: maximum before collapse (slumping, cascading) or steady
        mean (rolling; slipping, with a note).
    angle_mean_deg, angle_max_deg, angle_std_deg : float
        Steady mean, mean maximum before collapse, standard deviation [deg].
    angle_sem_deg : float or None
        Batch-means standard error of the steady mean [deg] (None, with a note, if too short).
    regime : str
        slipping, slumping, rolling or cascading.
    froude : float
        omega^2 R / g [-].
    angle_series : tuple of (t_s, angle_deg)
        Time since the drum started turning [s], angle [deg].
    n_particles, n_spheres : int
    dt_s : float [s]; steps : int; simulated_s : float [s] (fill and turning);
    wall_s : float [s] (the whole call); sphere_steps_per_s : float
    overlap_mean, overlap_max : float, sphere-pair overlap over the smaller radius [-]
    params : dict, everything that defined the run (configuration, drum, materials, time step,
        engine settings, the settled bed, provenance; ``parts``: the step each part of a resumed
        run started from, when, and its code's commit)
    notes : tuple of str
    series : AngleSeriesResult; regime_result : RegimeResult; bed : BedReport
    frames : DataFrame of the angle frames (time, angle, flow measures)
    files : dict, name -> path of the files written
    snapshots : dict, "start"/"end" -> the frame data drawn (for `plot`)
    """

    angle_deg: float
    angle_mean_deg: float
    angle_max_deg: float
    angle_std_deg: float
    angle_sem_deg: float | None
    regime: str
    froude: float
    angle_series: tuple
    n_particles: int
    n_spheres: int
    dt_s: float
    steps: int
    simulated_s: float
    wall_s: float
    sphere_steps_per_s: float
    overlap_mean: float
    overlap_max: float
    params: dict
    notes: tuple = field(default=())
    series: object = None
    regime_result: object = None
    bed: object = None
    frames: object = None
    files: dict = field(default_factory=dict)
    snapshots: dict = field(default_factory=dict)

    _FIELDS = ("angle_deg", "angle_mean_deg", "angle_max_deg", "angle_std_deg", "angle_sem_deg",
               "regime", "froude", "angle_series", "n_particles", "n_spheres", "dt_s", "steps",
               "simulated_s", "wall_s", "sphere_steps_per_s", "overlap_mean", "overlap_max",
               "params", "notes")

    def to_dict(self) -> dict:
        """The DESIGN.md fields (strict-JSON-able), plus ``steady`` (the series statistics),
        ``regime_detail``, ``bed`` and ``files``."""
        d = {k: getattr(self, k) for k in self._FIELDS}
        d["angle_series"] = [[float(t), float(a)] for t, a in self.angle_series]
        d["notes"] = list(self.notes)
        d["steady"] = self.series.to_dict() if self.series is not None else None
        d["regime_detail"] = self.regime_result.to_dict() if self.regime_result is not None else None
        d["bed"] = self.bed.to_dict() if self.bed is not None else None
        d["files"] = {k: str(v) for k, v in self.files.items()}
        return d

    def to_frame(self) -> pd.DataFrame:
        """The angle frames: t_s, angle_deg and the flow measures of each frame."""
        if isinstance(self.frames, pd.DataFrame):
            return self.frames.copy()
        return pd.DataFrame(list(self.angle_series), columns=["t_s", "angle_deg"])

    def summary(self) -> str:
        sem = "n/a" if self.angle_sem_deg is None else f"{self.angle_sem_deg:.2f}"
        p = self.params
        lines = [
            "Rotating-drum simulation" + (f" (preset {p.get('preset')})" if p.get("preset") else ""),
            f"  dynamic angle     {self.angle_deg:7.2f} deg  ({self.series.angle_rule.replace('_', ' ') if self.series else ''})",
            f"  steady mean       {self.angle_mean_deg:7.2f} deg  s.d. {self.angle_std_deg:.2f}, s.e. {sem} (batch means)",
            f"  max before collapse {self.angle_max_deg:5.2f} deg",
            f"  regime            {self.regime}" + (f"  ({self.regime_result.reason})" if self.regime_result else ""),
            f"  Froude            {self.froude:.4g}",
            f"  particles         {self.n_particles} ({self.n_spheres} spheres)",
            f"  time step         {self.dt_s:.4g} s, {self.steps} steps, {self.simulated_s:.3g} s simulated",
            f"  wall time         {self.wall_s:.1f} s ({self.sphere_steps_per_s:.3g} sphere-steps/s)",
            f"  overlap           mean {100 * self.overlap_mean:.2f} %, max {100 * self.overlap_max:.2f} % of the radius",
        ]
        if self.bed is not None:
            b = self.bed
            lines.append(f"  settled bed       fill {b.fill_ratio:.3f} (target {b.target_fill_ratio:.3f}), "
                         f"bulk density {b.bulk_density_kg_m3:.0f} kg/m^3, packing {b.packing_fraction:.3f}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self):
        import html
        return "<pre>" + html.escape(self.summary()) + "</pre>"

    def plot(self, ax=None):
        """The angle series with its steady start, steady mean and maxima before collapse;
        returns the matplotlib Figure."""
        if ax is None:
            import matplotlib.pyplot as plt
            fig, ax = plt.subplots(figsize=(7, 3.5))
        else:
            fig = ax.figure
        s = np.asarray(self.angle_series, dtype=float).reshape(-1, 2)
        ax.plot(s[:, 0], s[:, 1], lw=1, color="0.3", label="angle per frame")
        if self.series is not None:
            ax.axvline(self.series.steady_start_s, color="tab:green", ls=":", label="steady from")
            ax.axhline(self.angle_mean_deg, color="tab:blue", ls="--",
                       label=f"steady mean {self.angle_mean_deg:.1f} deg")
            if self.series.collapse_times_s:
                ax.plot(self.series.collapse_times_s, self.series.collapse_angles_deg, "v",
                        color="tab:red", label="max before collapse")
        ax.set_xlabel("time since the drum started turning [s]")
        ax.set_ylabel("dynamic angle [deg]")
        ax.set_title(f"{self.regime}: {self.angle_deg:.1f} deg")
        ax.legend(fontsize=8, loc="best")
        fig.tight_layout()
        return fig
