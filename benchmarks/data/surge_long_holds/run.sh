#!/bin/bash
# VibroSurge-v1 with the supply rate held 15-20 s instead of 8-12 s (task_options
# supply_period), the candidate for VibroSurge-v2: the gates on the protocol's 50 episodes.
# Two streams (one per core); each result is kept once written (rerun skips it).
# (2026-12-18: gates50_constants_a was stopped once 2.0 Q_nom had failed gate 1.)
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
OPT='{"supply_period": [15.0, 20.0]}'
D=benchmarks/data/surge_long_holds
run() {  # tag controllers episodes difficulty
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes $3 --controllers $2 --difficulty $4 --task-options "$OPT" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
(run gates50_reference_random reference,random 50 medium
 run gates50_constants_a constantx1.5,constantx1.8 50 medium) &
(run gates50_oracle oracle 50 medium
 run gates50_constants_b constantx1.65,constantx2.0 50 medium
 run gates4_reference_easy reference 4 easy) &
wait
echo "all done $(date +%T)"
