#!/usr/bin/env python3
"""Side-by-side CMA-ES comparison: pycma (`cma`), CyberAgent `cmaes` and `choreo bench cma`.

Cases: P1 (x0 = 0.1·1, σ0 = 0.1) and P2 (x0 = 3·1, σ0 = 2) × sphere / ellipsoid (cond 1e6) /
Rosenbrock at n = 20, and IPOP on Rastrigin n = 10 (x0 = 3·1, σ0 = 2); stop at f < 1e-8,
default population, 5 seeds. Prints one markdown table (medians; overhead = wall time outside
the objective per generation). Not part of the test run.

    pip install cma cmaes
    cargo build --release -p cli
    python3 bench/compare_cma.py [--choreo target/release/choreo] [--seeds 5]
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore")
import cma  # noqa: E402
from cmaes import CMA  # noqa: E402

TARGET = 1e-8


def sphere(x):
    return float(np.dot(x, x))


def ellipsoid(x):
    n = len(x)
    w = 1e6 ** (np.arange(n) / (n - 1))
    return float(np.dot(w, np.asarray(x) ** 2))


def rosenbrock(x):
    x = np.asarray(x)
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def rastrigin(x):
    x = np.asarray(x)
    return float(10.0 * len(x) + np.sum(x * x - 10.0 * np.cos(2.0 * math.pi * x)))


FUNS = {"sphere": sphere, "ellipsoid": ellipsoid, "rosenbrock": rosenbrock, "rastrigin": rastrigin}


class Timed:
    """Objective wrapper accumulating evaluation time and counts."""

    def __init__(self, f):
        self.f, self.t, self.n = f, 0.0, 0

    def __call__(self, x):
        t0 = time.perf_counter()
        v = self.f(x)
        self.t += time.perf_counter() - t0
        self.n += 1
        return v


def run_pycma(fname, n, x0, s0, seed, ipop, max_evals):
    f = Timed(FUNS[fname])
    t0 = time.perf_counter()
    gens, best, popsize, restarts = 0, math.inf, None, 0
    while True:
        opts = {"seed": seed + 1000 * restarts, "ftarget": TARGET, "verbose": -9,
                "maxfevals": max_evals - f.n}
        if popsize:
            opts["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(n * [x0], s0, opts)
        while not es.stop():
            X = es.ask()
            es.tell(X, [f(x) for x in X])
            gens += 1
        best = min(best, es.result.fbest)
        if best <= TARGET or not ipop or f.n >= max_evals or restarts >= 20:
            break
        popsize = 2 * es.popsize
        restarts += 1
    wall = time.perf_counter() - t0
    return dict(evals=f.n, success=best <= TARGET, wall=wall, over=(wall - f.t) / max(gens, 1) * 1e6)


def run_cmaes(fname, n, x0, s0, seed, ipop, max_evals):
    f = Timed(FUNS[fname])
    t0 = time.perf_counter()
    gens, best, popsize, restarts = 0, math.inf, None, 0
    while True:
        kw = dict(mean=np.full(n, x0, dtype=float), sigma=s0, seed=seed + 1000 * restarts)
        if popsize:
            kw["population_size"] = popsize
        opt = CMA(**kw)
        done = False
        while not done:
            sols = []
            for _ in range(opt.population_size):
                x = opt.ask()
                v = f(x)
                sols.append((x, v))
                best = min(best, v)
            opt.tell(sols)
            gens += 1
            done = best <= TARGET or opt.should_stop() or f.n >= max_evals
        if best <= TARGET or not ipop or f.n >= max_evals or restarts >= 20:
            break
        popsize = 2 * opt.population_size
        restarts += 1
    wall = time.perf_counter() - t0
    return dict(evals=f.n, success=best <= TARGET, wall=wall, over=(wall - f.t) / max(gens, 1) * 1e6)


def run_choreo(exe, fname, n, x0, s0, seeds, ipop, max_evals):
    cmd = [exe, "bench", "cma", "--problem", fname, "--dim", str(n), "--x0", str(x0),
           "--sigma0", str(s0), "--seeds", str(seeds), "--target", str(TARGET),
           "--max-evals", str(max_evals), "--json"]
    if ipop:
        cmd += ["--restarts", "ipop"]
    out = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    return [dict(evals=r["evaluations"], success=r["success"], wall=r["wall_s"],
                 over=r["overhead_us_per_gen"], trim=r["strategy_us_per_gen_trimmed"])
            for r in out["runs"]]


def summarize(runs):
    ok = [r["evals"] for r in runs if r["success"]]
    return dict(
        med=statistics.median(ok) if ok else float("nan"),
        succ=len(ok),
        over=statistics.median(r["over"] for r in runs),
        wall=statistics.median(r["wall"] for r in runs),
        trim=statistics.median(r.get("trim", float("nan")) for r in runs),
    )


def main():
    ap = argparse.ArgumentParser()
    here = os.path.dirname(os.path.abspath(__file__))
    default_exe = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(here, "..", "target")),
                               "release", "choreo")
    ap.add_argument("--choreo", default=default_exe)
    ap.add_argument("--seeds", type=int, default=5)
    a = ap.parse_args()
    cases = []
    for pname, x0, s0 in (("P1", 0.1, 0.1), ("P2", 3.0, 2.0)):
        for fname in ("sphere", "ellipsoid", "rosenbrock"):
            cases.append((f"{pname} {fname} n=20", fname, 20, x0, s0, False, 200_000))
    cases.append(("IPOP rastrigin n=10", "rastrigin", 10, 3.0, 2.0, True, 2_000_000))
    print("| case | pycma evals (ok) | cmaes evals (ok) | choreo evals (ok) | choreo/pycma "
          "| outside-objective µs/gen pycma / cmaes / choreo | choreo ask+tell µs (trimmed) "
          "| wall s pycma / cmaes / choreo |")
    print("|---|---|---|---|---|---|---|---|")
    for label, fname, n, x0, s0, ipop, budget in cases:
        seeds = range(1, a.seeds + 1)
        p = summarize([run_pycma(fname, n, x0, s0, s, ipop, budget) for s in seeds])
        c = summarize([run_cmaes(fname, n, x0, s0, s, ipop, budget) for s in seeds])
        r = summarize(run_choreo(a.choreo, fname, n, x0, s0, a.seeds, ipop, budget))
        ratio = r["med"] / p["med"] if p["med"] == p["med"] and p["med"] > 0 else float("nan")
        print(f"| {label} | {p['med']:.0f} ({p['succ']}/{a.seeds}) | {c['med']:.0f} ({c['succ']}/{a.seeds}) "
              f"| {r['med']:.0f} ({r['succ']}/{a.seeds}) | {ratio:.2f} "
              f"| {p['over']:.0f} / {c['over']:.0f} / {r['over']:.1f} | {r['trim']:.1f} "
              f"| {p['wall']:.3f} / {c['wall']:.3f} / {r['wall']:.4f} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
