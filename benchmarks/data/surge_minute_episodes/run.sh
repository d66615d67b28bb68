#!/bin/bash
# a rejected VibroSurge-v1 design: 60 s episodes (600 x 0.1 s), supply held 12-18 s; stopped
# after the random drive (seed spread of J_ref 11.8 %: worse than v0), docs/tasks.md VibroSurge-v1
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
OPT='{"supply_period": [12, 18]}'
D=benchmarks/data/surge_minute_episodes
run() {  # name episodes
  out=$D/gates$2_$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $2 $(date +%T)"
  python benchmarks/surge_gates.py --episodes $2 --controllers $1 --steps 600 --task-options "$OPT" --out $out.tmp > $D/log_$1_$2.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $2 $(date +%T): $(tail -1 $D/log_$1_$2.txt)"
}
run reference 50
run random 50
run constant0,constant1,constant2,constant3,constant4 5
run oracle 50
