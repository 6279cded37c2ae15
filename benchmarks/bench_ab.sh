#!/bin/bash
# Paired A/B timing of two checkouts of seedcal with the same benchmark, alternating, so both see
# the machine in the same minutes (this host's rate moves by up to 30 % between processes minutes
# apart). Each output line is prefixed by the side (old, new) and the round.
#
#   benchmarks/bench_ab.sh OLD_CHECKOUT NEW_CHECKOUT ROUNDS benchmarks/bench_engine.py --n 8000 --json
#
# (make OLD_CHECKOUT with `git worktree add /tmp/old COMMIT`). The Python is this checkout's
# .venv; each side imports its own packages (its folder first on sys.path).
set -euo pipefail
old=$1 new=$2 rounds=$3
shift 3
py="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/python"
for i in $(seq 1 "$rounds"); do
  for side in old new; do
    if [ "$side" = old ]; then dir=$old; else dir=$new; fi
    (cd "$dir" && PYTHONPATH="$dir" "$py" "$@" 2>/dev/null | sed "s/^/$side $i /")
  done
done
