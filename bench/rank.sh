#!/bin/bash
# Issue 8 figures: ranking table, MDS plots and re-ranking times on the three example graphs.
# Usage: bench/rank.sh MOTION_DIR OUT_DIR   (release build of choreo on PATH or in $CHOREO)
set -euo pipefail
DB=${1:?motion directory (choreo motion build)}
OUT=${2:?output directory}
CHOREO=${CHOREO:-choreo}
mkdir -p "$OUT"
echo '{"collision": 1.0, "diversity": 2.0}' > "$OUT/rerank_weights.json"
for g in movie payback tournament; do
  S="$OUT/scenes_$g"
  [ -f "$S/scenes.bin" ] || "$CHOREO" scene generate --graph assets/scenes/$g.json --db "$DB" \
      --count 1000 --seed 1 --out "$S" --json > "$OUT/generate_$g.json"
  for m in quality visualrank divrank divrank-cumulative; do
    "$CHOREO" scene rank --scenes "$S" --db "$DB" --method $m --top 10 \
        --rerank "$OUT/rerank_weights.json" --repeat 5 --json > "$OUT/rank_${g}_$m.json"
  done
  "$CHOREO" scene plot --scenes "$S" --db "$DB" --out "$OUT/mds_$g.png" --top 10 --json \
      > "$OUT/plot_$g.json"
done
