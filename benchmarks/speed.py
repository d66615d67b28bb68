"""Speed benchmark of the DEM kernels; writes docs/speed.md's table and docs/speed.png.

    python benchmarks/speed.py            # full run (a few minutes)
    python benchmarks/speed.py --quick    # two sizes, no compile-time probe

Same as ``vibrogym bench``; the code is in ``vibrogym/studies/bench.py``.
"""
import sys

from vibrogym.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
