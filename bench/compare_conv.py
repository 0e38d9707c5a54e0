#!/usr/bin/env python3
"""Times one forward + MSE + backward + Adam step of the visuomotor convolution stack
(64x64x1 depth images -> conv 8x8/4 -> 16, 4x4/2 -> 32, 3x3/1 -> 32, tanh after each;
18,512 parameters; the net of `choreo bench conv`) in PyTorch on the CPU with one thread,
beside `choreo bench conv` from the same run. The input-image gradient is not computed by
either side.

Usage: python3 bench/compare_conv.py [--choreo target/release/choreo] [--iters 50]
Needs torch (CPU) in the interpreter that runs it. Prints JSON lines, one per batch size.
"""
import argparse

from compare_mlp import choreo_bench, compare_line, median_step_seconds, torch_training_step


def torch_step_time(batch, iters, repeats):
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(1)
    net = torch.nn.Sequential(
        torch.nn.Conv2d(1, 16, 8, stride=4), torch.nn.Tanh(),
        torch.nn.Conv2d(16, 32, 4, stride=2), torch.nn.Tanh(),
        torch.nn.Conv2d(32, 32, 3, stride=1), torch.nn.Tanh(),
    )
    x = torch.rand(batch, 1, 64, 64)
    t = torch.rand(batch, 32, 4, 4) - 0.5
    sec = median_step_seconds(torch_training_step(net, x, t), iters, repeats)
    return sec, sum(p.numel() for p in net.parameters()), torch.__version__


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--choreo", default="target/release/choreo")
    ap.add_argument("--iters", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batches", default="1,32")
    a = ap.parse_args()
    # Forward MACs per sample: 15*15*(8*8*1)*16 + 6*6*(4*4*16)*32 + 4*4*(3*3*32)*32;
    # backward: dW of every layer + dX of the last two.
    layers = [15 * 15 * 64 * 16, 6 * 6 * 256 * 32, 4 * 4 * 288 * 32]
    fwd, dx = sum(layers), sum(layers[1:])
    for b in [int(s) for s in a.batches.split(",")]:
        flops = 2.0 * b * (2 * fwd + dx)
        sec, params, version = torch_step_time(b, a.iters, a.repeats)
        ours = choreo_bench(a.choreo, "conv", b, a.iters, a.repeats)
        print(compare_line(b, params, version, sec, flops, ours))

if __name__ == "__main__":
    main()
