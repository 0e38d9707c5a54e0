#!/usr/bin/env python3
"""Where a shadow solve's mismatch lies: pixels of `mismatch.png` (written by
`choreo shadow solve`) counted per horizontal band of rows, by kind.

    python3 bench/mismatch_bands.py DIR/mismatch.png [--band 32]

Kinds follow `shadow_raster::picture`: matched (grey), missed (target without shadow,
green), spilled (shadow outside the target, red). Also prints the IoU with each band's
spilled pixels left out, which bounds what fixing that band alone could give.
Needs Pillow (`pip install pillow`); not part of the test run.
"""

import argparse
import sys

from PIL import Image

MATCHED = (150, 150, 150)
MISSED = (40, 170, 60)
SPILLED = (220, 40, 40)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mismatch", help="mismatch.png of a solve")
    ap.add_argument("--band", type=int, default=32, help="rows per band")
    args = ap.parse_args()
    try:
        img = Image.open(args.mismatch).convert("RGB")
    except OSError as e:
        print(f"{args.mismatch}: cannot read the PNG: {e}", file=sys.stderr)
        return 2
    if args.band < 1:
        print(f"--band {args.band}: expected at least 1 row", file=sys.stderr)
        return 2
    w, h = img.size
    px = img.load()
    rows = []
    for y0 in range(0, h, args.band):
        counts = {MATCHED: 0, MISSED: 0, SPILLED: 0}
        for y in range(y0, min(y0 + args.band, h)):
            for x in range(w):
                c = px[x, y]
                if c in counts:
                    counts[c] += 1
        rows.append((y0, counts[MATCHED], counts[MISSED], counts[SPILLED]))
    both = sum(r[1] for r in rows)
    missed = sum(r[2] for r in rows)
    spilled = sum(r[3] for r in rows)
    union = both + missed + spilled
    if union == 0:
        print(f"{args.mismatch}: no target or shadow pixels", file=sys.stderr)
        return 2
    print(f"IoU {both / union:.3f}: matched {both}, missed {missed}, spilled {spilled}")
    print("rows      matched  missed  spilled  IoU without this band's spill")
    for y0, m, mi, sp in rows:
        if m + mi + sp == 0:
            continue
        print(f"{y0:3d}-{min(y0 + args.band, h) - 1:3d}  {m:8d} {mi:7d} {sp:8d}  {both / (union - sp):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
