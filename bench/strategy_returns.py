#!/usr/bin/env python3
"""What each exploration strategy brought over a run: the mean return of the trajectories it put
into the replay memory (and, for the evolutionary strategy, of every episode CMA-ES simulated),
per stretch of simulated steps, from a run's iterations.csv (`choreo flight train`).

usage: bench/strategy_returns.py RUN_DIR [RUN_DIR ...] [--bins N]
Several runs (seeds) are pooled: each bin averages their trajectories, weighted by count.
"""
import csv
import os
import sys


def main(argv):
    bins = 8
    if "--bins" in argv:
        k = argv.index("--bins")
        bins = int(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    if not argv:
        sys.exit(__doc__)
    rows = []
    for d in argv:
        path = os.path.join(d, "iterations.csv")
        try:
            with open(path) as f:
                rows += list(csv.DictReader(f))
        except OSError as e:
            sys.exit(f"{path}: cannot read ({e.strerror})")
    if not rows:
        sys.exit("no iterations in the runs given")
    last = max(float(r["steps"]) for r in rows)
    print(f"{'steps up to':>11}  {'exploit':>8}  {'random':>8}  {'evo kept':>8}  {'evo all':>8}")
    for b in range(bins):
        lo, hi = last * b / bins, last * (b + 1) / bins
        sel = [r for r in rows if lo < float(r["steps"]) <= hi]
        cells = []
        for strategy, kind in [("exploit", "kept"), ("random", "kept"), ("evo", "kept"), ("evo", "simulated")]:
            rs = [r for r in sel if r["strategy"] == strategy]
            n = sum(int(r[kind]) for r in rs)
            mean = sum(float(r[f"{kind}_return"]) * int(r[kind]) for r in rs) / n if n else float("nan")
            cells.append(f"{mean:8.1f}")
        print(f"{int(hi):>11}  " + "  ".join(cells))


if __name__ == "__main__":
    main(sys.argv[1:])
