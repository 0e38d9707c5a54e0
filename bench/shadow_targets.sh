#!/usr/bin/env bash
# The seven shipped targets and both shipped sequences through `choreo shadow solve` /
# `choreo shadow animate` on defaults; prints the BENCHMARKS.md tables.
# Usage: bash bench/shadow_targets.sh [OUT_DIR] [TIME_BUDGET_SECONDS] [COMPLEX_BUDGET_SECONDS]
# The two triangles (the simple shapes) get TIME_BUDGET, the other five shapes and the
# sequences COMPLEX_BUDGET (default: the same). TARGETS / SEQUENCES (space-separated names)
# rerun only those; the tables read every result already in OUT_DIR.
set -euo pipefail
out=${1:-out/bench_shadow}
budget=${2:-240}
complex=${3:-$budget}
cargo build --release -q -p cli
choreo=${CARGO_TARGET_DIR:-target}/release/choreo
mkdir -p "$out"
for t in ${TARGETS-triangle triangle_inverted tshirt car elephant rabbit violin}; do
  case $t in triangle|triangle_inverted) b=$budget ;; *) b=$complex ;; esac
  "$choreo" shadow solve --target "assets/targets/${t}_filled.png" --time-budget "$b" \
    --out "$out/$t" --json > "$out/$t.json"
done
for s in ${SEQUENCES-rabbit_ears elephant_trunk}; do
  "$choreo" shadow animate --targets "assets/sequences/$s" --time-budget "$complex" \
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
