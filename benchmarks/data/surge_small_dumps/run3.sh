#!/bin/bash
# the search pick 2.0 Q_nom's neighbours on all 50 episodes (1.8 scored better: S 50.5)
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
MED='{"dump_size": [5, 20], "dump_interval": [1.0, 2.0]}'
D=benchmarks/data/surge_small_dumps
python benchmarks/surge_gates.py --episodes 50 --controllers constantx1.8,constantx2.2 --task-options "$MED" --out $D/gates50_constants_near_best.json.tmp > $D/log_gates50_constants_near_best.txt 2>&1 && mv $D/gates50_constants_near_best.json.tmp $D/gates50_constants_near_best.json
echo done $(date +%T)
