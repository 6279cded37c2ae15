"""Benchmark (not a test): where a cold Numba compile of seedcal's kernels spends its CPU.

Runs the default tier's kernel warm-up (`tests/kernel_warmup.py`'s parts: the tiny periodic and
closed drums, then the virtual lab's drop, collide and incline) in a fresh process with an
empty kernel cache, and times every `Dispatcher.compile` in CPU seconds (`time.process_time`,
so a loaded machine lengthens the wall time but hardly the figures). A kernel's time includes
the kernels it calls that compile inside it (callees are compiled on first call, while the
caller is typed), so each line names the depth it was compiled at (0: called from Python).

``--serial`` also compiles the parallel kernels (``dem_core.config.PARALLEL_JIT``) without
``parallel=True``, to show what Numba's parallel transform (each prange body is typed and
lowered again as a gufunc) costs on its own; the engine never runs that way (serial builds ran
0.59-0.72 x as fast on one thread: docs/performance.md).

    .venv/bin/python benchmarks/bench_compile.py [--serial] [--opt 0-3] [--top 15] [--json OUT]

``--opt`` sets Numba's LLVM optimisation level (NUMBA_OPT, default 3) in the child, to show how
much of a compile is LLVM's optimisation and how much Numba's own typing and lowering.

Each mode runs in a subprocess of its own, so the cache and Numba's state start cold.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine_info import describe  # noqa: E402


def _child(serial: bool) -> dict:
    """In the fresh process: compile through the warm-up's parts and time each compile."""
    import numba
    if serial:   # before dem_core is imported: its modules take `jit` from numba at import
        plain = numba.jit

        def jit(*args, **kwargs):
            kwargs.pop("parallel", None)
            return plain(*args, **kwargs)
        numba.jit = jit
    from numba.core.dispatcher import Dispatcher
    original = Dispatcher.compile
    depth = [0]
    compiles = []

    def timed(self, sig):
        depth[0] += 1
        t = time.process_time()
        try:
            return original(self, sig)
        finally:
            depth[0] -= 1
            compiles.append({"kernel": f"{self.py_func.__module__}.{self.py_func.__qualname__}",
                             "depth": depth[0], "cpu_s": time.process_time() - t})
    Dispatcher.compile = timed
    sys.path.insert(0, str(ROOT / "tests"))
    import kernel_warmup
    parts = {}
    for name, part in kernel_warmup.PARTS.items():
        t_cpu, t_wall = time.process_time(), time.perf_counter()
        part()
        parts[name] = {"cpu_s": time.process_time() - t_cpu, "wall_s": time.perf_counter() - t_wall}
    return {"serial": serial, "parts": parts, "compiles": compiles,
            "top_level_cpu_s": sum(c["cpu_s"] for c in compiles if c["depth"] == 0)}


def run(serial: bool, opt: int | None = None) -> dict:
    """One mode in a subprocess with an empty NUMBA_CACHE_DIR; its JSON report."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1",
                   PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
        if opt is not None:
            env["NUMBA_OPT"] = str(opt)
        out = subprocess.run([sys.executable, __file__, "--child"] + (["--serial"] if serial else []),
                             env=env, cwd=ROOT, capture_output=True, text=True, check=False)
        if out.returncode != 0:
            raise SystemExit(f"bench_compile: the {'serial' if serial else 'parallel'} run failed:\n{out.stderr}")
        return json.loads(out.stdout.strip().splitlines()[-1])


def table(report: dict, top: int) -> str:
    lines = [f"{'CPU [s]':>8}  depth  kernel"]
    for c in sorted(report["compiles"], key=lambda c: -c["cpu_s"])[:top]:
        lines.append(f"{c['cpu_s']:8.1f}  {c['depth']:5d}  {c['kernel']}")
    parts = ", ".join(f"{k} {v['cpu_s']:.1f} s CPU" for k, v in report["parts"].items())
    lines.append(f"{len(report['compiles'])} compiles; top-level kernels {report['top_level_cpu_s']:.1f} s CPU "
                 f"in all; the warm-up's parts: {parts}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--serial", action="store_true", help="also compile the parallel kernels without parallel=True")
    ap.add_argument("--opt", type=int, choices=range(4), help="Numba's optimisation level NUMBA_OPT in the child")
    ap.add_argument("--top", type=int, default=15, help="kernels listed per mode")
    ap.add_argument("--json", help="write both modes' reports here")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_child(args.serial)))
        return 0
    print("command: " + " ".join([Path(sys.executable).name, *sys.argv]))
    print("machine: " + describe())
    import numba
    print(f"NUMBA_OPT: {args.opt if args.opt is not None else int(numba.config.OPT)}")
    reports = {"parallel": run(False, args.opt)}
    if args.serial:
        reports["serial"] = run(True, args.opt)
    for mode, rep in reports.items():
        print(f"\n{mode} kernels (as the engine runs them)" if mode == "parallel" else
              "\nserial: the same kernels without parallel=True (not how the engine runs)")
        print(table(rep, args.top))
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": describe(), "reports": reports}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
