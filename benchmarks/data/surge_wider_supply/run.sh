#!/bin/bash
# VibroSurge-v1 with medium's supply range widened from r = 2.5 to 2.75 (task_options
# supply_ratio; the candidate for VibroSurge-v2, chosen by pilot.sh): the gates on the
# protocol's 50 episodes.  Two streams (one per core); a result once written is kept.
# (2026-12-18: gates50_constants_low was stopped for time once gate 4 had failed.)
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
OPT='{"supply_ratio": 2.75}'
D=benchmarks/data/surge_wider_supply
run() {  # tag controllers episodes difficulty
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes $3 --controllers $2 --difficulty $4 --task-options "$OPT" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
(run gates50_reference_random reference,random 50 medium
 run gates50_constants_low constantx1.5,constantx1.65 50 medium) &
(run gates50_oracle oracle 50 medium
 run gates50_constants_high constantx1.8,constantx2.0 50 medium) &
wait
echo "all done $(date +%T)"
