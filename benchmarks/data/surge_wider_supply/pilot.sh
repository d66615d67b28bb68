#!/bin/bash
# Pilot (10 episodes) of VibroSurge-v1 with a wider supply range than v1's r = 2.5:
# r = 2.75 and 3.0 (task_options supply_ratio), reference, random and four constants.
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
D=benchmarks/data/surge_wider_supply
run() {  # tag ratio
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes 10 --controllers reference,random,constantx1.8,constantx2.0,constantx2.2,constantx2.5 --task-options "{\"supply_ratio\": $2}" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
run pilot10_ratio2.75 2.75 &
run pilot10_ratio3.0 3.0 &
wait
