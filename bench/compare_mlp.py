#!/usr/bin/env python3
"""Times one forward + MSE + backward + Adam step of the tanh 60-64-64-34 MLP (10,274
parameters, the net of `choreo bench mlp`) in PyTorch on the CPU with one thread, beside
`choreo bench mlp` from the same run.

Usage: python3 bench/compare_mlp.py [--choreo target/release/choreo] [--iters 2000]
Needs torch (CPU) in the interpreter that runs it. Prints JSON lines, one per batch size.
"""
import argparse
import json
import statistics
import subprocess
import time


def median_step_seconds(step, iters, repeats):
    """Median over `repeats` of the mean time of `iters` calls of `step`, after a warm-up."""
    for _ in range(iters // 10 + 1):
        step()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(iters):
            step()
        times.append((time.perf_counter() - t0) / iters)
    return statistics.median(times)


def torch_training_step(net, x, t):
    """One zero_grad + MSE + backward + Adam step of `net` on (x, t), as a closure."""
    import torch

    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    loss_fn = torch.nn.MSELoss()

    def step():
        opt.zero_grad(set_to_none=True)
        loss = loss_fn(net(x), t)
        loss.backward()
        opt.step()

    return step


def choreo_bench(choreo, what, batch, iters, repeats):
    """`choreo bench WHAT --json` from the same run."""
    out = subprocess.run(
        [choreo, "bench", what, "--batch", str(batch), "--iters", str(iters),
         "--repeats", str(repeats), "--json"],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def compare_line(batch, params, version, sec, flops, ours):
    return json.dumps({
        "batch": batch,
        "params": params,
        "torch_version": version,
        "torch_us_per_step": sec * 1e6,
        "torch_gflops": flops / sec / 1e9,
        "choreo_us_per_step": ours["us_per_step"],
        "choreo_gflops": ours["gflops"],
        "choreo_isa": ours.get("isa"),
        "speedup": sec * 1e6 / ours["us_per_step"],
    })


def torch_step_time(batch, iters, repeats):
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(1)
    net = torch.nn.Sequential(
        torch.nn.Linear(60, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, 64), torch.nn.Tanh(),
        torch.nn.Linear(64, 34),
    )
    x = torch.rand(batch, 60) * 2 - 1
    t = torch.rand(batch, 34) - 0.5
    sec = median_step_seconds(torch_training_step(net, x, t), iters, repeats)
    return sec, sum(p.numel() for p in net.parameters()), torch.__version__


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--choreo", default="target/release/choreo")
    ap.add_argument("--iters", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batches", default="1,32,256")
    a = ap.parse_args()
    macs = 60 * 64 + 64 * 64 + 64 * 34
    bwd_in = 64 * 64 + 64 * 34
    for b in [int(s) for s in a.batches.split(",")]:
        flops = 2.0 * b * (2 * macs + bwd_in)
        sec, params, version = torch_step_time(b, a.iters, a.repeats)
        ours = choreo_bench(a.choreo, "mlp", b, a.iters, a.repeats)
        print(compare_line(b, params, version, sec, flops, ours))

if __name__ == "__main__":
    main()
