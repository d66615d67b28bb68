#!/bin/bash
# Pilot of VibroSurge-v1 with a larger surge bin: hopper_capacity 120 instead of 80 (six of
# v1's largest dumps instead of four; n_particles 170 keeps the same 50 outside the hopper),
# v1's supply otherwise.  The inlet's reservoir sets no head from its content, so the flow
# map is the 80-particle hopper's.  Reference and random on 20 episodes, constants on 10.
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
D=benchmarks/data/surge_large_bin
SCENE='{"hopper_capacity": 120, "n_particles": 170}'
run() {  # tag controllers episodes
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes $3 --controllers $2 --scene-overrides "$SCENE" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
case "$1" in
  a) run pilot20_reference_random reference,random 20 ;;
  b) run pilot10_constants constantx1.8,constantx2.0,constantx2.2 10 ;;
esac
# continuation: episodes 20-49 of reference and random (all 50 for gate 4)
if [ "$1" = c ]; then
  out=$D/pilot30_reference_random_from20.json
  [ -s $out ] && { echo "skip $out"; exit 0; }
  echo "start c $(date +%T)"
  python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes 30 --start 20 --controllers reference,random --scene-overrides "$SCENE" --out $out.tmp > $D/log_pilot30_reference_random_from20.txt 2>&1 && mv $out.tmp $out
  echo "done c $(date +%T): $(tail -1 $D/log_pilot30_reference_random_from20.txt)"
fi
