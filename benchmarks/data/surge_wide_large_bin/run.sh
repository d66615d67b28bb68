#!/bin/bash
# The next candidate for VibroSurge-v2: VibroSurge-v1 with medium's supply range 2.75 (was 2.5)
# and a 120-particle hopper (was 80; n_particles 170 keeps the same 50 outside it): gates 1
# and 4 on the protocol's 50 episodes (the oracle, gate 3, passed at 171.6 with the range
# alone and is not rerun here).  Two streams (one per core); a result once written is kept.
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
OPT='{"supply_ratio": 2.75}'
SCENE='{"hopper_capacity": 120, "n_particles": 170}'
D=benchmarks/data/surge_wide_large_bin
run() {  # tag controllers episodes
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes $3 --controllers $2 --task-options "$OPT" --scene-overrides "$SCENE" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
[ "$1" = more ] || run gates50_reference_random reference,random 50 &
[ "$1" = more ] || run gates50_constants constantx1.8,constantx2.0 50 &
wait
echo "all done $(date +%T)"
# second part (run.sh more): the oracle (gate 3) and two constants below 1.8 Q_nom.  The
# reference at easy (gate 2) needs easy's own range: not with $OPT.
if [ "$1" = more ]; then
  run gates50_oracle oracle 50 &
  run gates50_constants_low constantx1.5,constantx1.65 50 &
  wait
fi
