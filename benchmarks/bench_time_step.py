"""How the drum presets' time-step safety changes a contact's restitution.

The presets take dt = safety x min(Rayleigh time, Hertz contact time / 10), the Hertz time at
`impact_speed_m_s` (2.5 m/s, a conservative bound on the drum's collisions). Safety 0.5 gives
20 steps per contact at that speed, safety 1.0 gives 10. This runs the virtual lab's head-on
collisions of two 4-sphere seeds (smoke's seed) and of one seed onto a 304 plate, at the step
each safety gives for 2.5 m/s, at approach speeds from 2.5 m/s down to the drum's cascade
speeds, and prints the measured restitution beside the pair's input (the analytic answer of
the damped Hertz law for a two-sphere contact) and beside the finest step's (safety 0.1): a
clump's flat impact on the plate touches with several spheres and comes out below the input at
every step, so there the finest step is the yardstick.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_time_step.py [--out FILE]

About a minute on one core. The drum's own answer to the same question (Table 9 at both
steps) is `bench_table9.py --committed --paired smoke_solid30_capped smoke_solid30_capped_safety1`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine_info import describe  # noqa: E402

SAFETIES = (0.1, 0.5, 1.0)
SPEEDS = (2.5, 1.0, 0.3)
DESIGN_SPEED = 2.5     # the presets' impact_speed_m_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="also write the table here")
    args = ap.parse_args(argv)
    from dem_core import lab

    lines = ["command: python benchmarks/bench_time_step.py", f"machine: {describe()}",
             "seed: 4-sphere clump (smoke's), shear modulus 1 MPa; dt from safety at 2.5 m/s",
             "",
             "| target | safety | dt [us] | steps per contact at 2.5 m/s | approach [m/s] | restitution | input | "
             "against the input | against safety 0.1 |",
             "|---|---|---|---|---|---|---|---|---|"]
    converged = {}
    for target in ("body", "plate"):
        for safety in SAFETIES:
            for speed in SPEEDS:
                r = lab.collide(shape="seed", spheres=4, speed=speed, target=target,
                                set={"seed.shear_modulus": 1e6, "safety": safety,
                                     "impact_speed_m_s": DESIGN_SPEED})
                dt = r.params["dt_s"]
                per_contact = r.params["hertz_time_s"] / dt     # at DESIGN_SPEED, as the step was set
                converged.setdefault((target, speed), r.restitution)     # SAFETIES[0] first
                err = r.restitution / r.input_restitution - 1.0
                step_err = r.restitution / converged[(target, speed)] - 1.0
                lines.append(f"| {target} | {safety:g} | {dt * 1e6:.1f} | {per_contact:.0f} | {speed:g} | "
                             f"{r.restitution:.4f} | {r.input_restitution:g} | {err:+.1%} | {step_err:+.1%} |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
