#!/usr/bin/env python3
"""Whose shadow spills where: each actor's panel of a shadow solve's `strip.png` (whole
shadow, actor 1, actor 2, ...) against the target of its `mismatch.png`, counted per
horizontal band of rows.

    python3 bench/strip_bands.py DIR [--band 32]

For every actor and band: the actor's shadow pixels and those of them outside the target
(its spill). Panels are found as the runs of columns between the strip's grey borders.
Needs Pillow (`pip install pillow`); not part of the test run.
"""

import argparse
import sys
from pathlib import Path

from PIL import Image

BORDER = (200, 200, 200)
BACKGROUND = (246, 244, 238)
MATCHED = (150, 150, 150)
MISSED = (40, 170, 60)


def near(a, b, tol=10):
    return sum(abs(x - y) for x, y in zip(a, b)) < tol


def panels(img, row):
    """(x0, x1) of each run of non-border columns along `row`."""
    w = img.size[0]
    px = img.load()
    out, start = [], None
    for x in range(w):
        border = near(px[x, row], BORDER)
        if not border and start is None:
            start = x
        if border and start is not None:
            out.append((start, x))
            start = None
    if start is not None:
        out.append((start, w))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="output directory of `choreo shadow solve`")
    ap.add_argument("--band", type=int, default=32, help="rows per band")
    args = ap.parse_args()
    d = Path(args.dir)
    try:
        strip = Image.open(d / "strip.png").convert("RGB")
        mismatch = Image.open(d / "mismatch.png").convert("RGB")
    except OSError as e:
        print(f"{d}: cannot read strip.png and mismatch.png: {e}", file=sys.stderr)
        return 2
    if args.band < 1:
        print(f"--band {args.band}: expected at least 1 row", file=sys.stderr)
        return 2
    w, h = mismatch.size
    mp = mismatch.load()
    target = [[near(mp[x, y], MATCHED) or near(mp[x, y], MISSED) for x in range(w)] for y in range(h)]
    # The first panel row below the top border.
    top = next(
        (y for y in range(strip.size[1]) if not near(strip.getpixel((strip.size[0] // 2, y)), BORDER)),
        0,
    )
    cols = [p for p in panels(strip, top + h // 2) if p[1] - p[0] >= w]
    if len(cols) < 2:
        print(f"{d / 'strip.png'}: expected the whole shadow and at least one actor panel", file=sys.stderr)
        return 2
    sp = strip.load()
    print("actor  rows     shadow  spilled")
    for a, (x0, _) in enumerate(cols[1:], start=1):
        for y0 in range(0, h, args.band):
            shadow = spilled = 0
            for y in range(y0, min(y0 + args.band, h)):
                for x in range(w):
                    if not near(sp[x0 + x, top + y], BACKGROUND, 30):
                        shadow += 1
                        spilled += not target[y][x]
            if shadow:
                print(f"{a:5}  {y0:3}-{min(y0 + args.band, h) - 1:3}  {shadow:6}  {spilled:7}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
