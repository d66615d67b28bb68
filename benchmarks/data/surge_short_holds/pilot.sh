#!/bin/bash
# Pilot (10 episodes) of VibroSurge-v1 with the supply rate held shorter than v1's 8-12 s:
# 4-6 s and 5-8 s (task_options supply_period), reference, random and three constants.
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
D=benchmarks/data/surge_short_holds
run() {  # tag hold_lo hold_hi
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes 10 --controllers reference,random,constantx1.8,constantx2.0,constantx2.2 --task-options "{\"supply_period\": [$2, $3]}" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
run pilot10_hold4-6 4.0 6.0 &
run pilot10_hold5-8 5.0 8.0 &
wait
