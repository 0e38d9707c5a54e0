#!/usr/bin/env bash
# The seven shipped targets and both shipped sequences through `choreo shadow solve` /
# `choreo shadow animate` on defaults; prints the BENCHMARKS.md tables.
# Usage: bash bench/shadow_targets.sh [OUT_DIR] [TIME_BUDGET_SECONDS]
set -euo pipefail
out=${1:-out/bench_shadow}
budget=${2:-240}
cargo build --release -q -p cli
choreo=target/release/choreo
mkdir -p "$out"
for t in triangle triangle_inverted tshirt car elephant rabbit violin; do
  "$choreo" shadow solve --target "assets/targets/${t}_filled.png" --time-budget "$budget" \
    --out "$out/$t" --json > "$out/$t.json"
done
for s in rabbit_ears elephant_trunk; do
  "$choreo" shadow animate --targets "assets/sequences/$s" --time-budget "$budget" \
    --out "$out/$s" --json > "$out/$s.json"
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("| target | IoU | contour RMS (px) | actors | min COM margin (m) | max penetration (m) | evaluations | seconds |")
print("|---|---|---|---|---|---|---|---|")
for t in ["triangle", "triangle_inverted", "tshirt", "car", "elephant", "rabbit", "violin"]:
    s = json.load(open(f"{out}/{t}.json"))
    print(f"| {t} | {s['iou']:.3f} | {s['contour_rms_px']:.2f} | {s['actors']} | {s['min_com_margin']:.3f} | "
          f"{s['max_penetration']:.3f} | {s['evaluations']} | {s['seconds']:.0f} |")
print()
print("| sequence | frames | actors | principal IoU | mean IoU | min IoU | mean joint speed (rad/s) | max foot drift (m) | seconds |")
print("|---|---|---|---|---|---|---|---|---|")
for q in ["rabbit_ears", "elephant_trunk"]:
    s = json.load(open(f"{out}/{q}.json"))
    print(f"| {q} | {s['frames']} | {s['actors']} | {s['principal_iou']:.3f} | {s['mean_iou']:.3f} | {s['min_iou']:.3f} | "
          f"{s['mean_joint_angular_velocity_rad_s']:.3f} | {s['max_contact_drift_m']:.3f} | {s['seconds']:.0f} |")
PY
