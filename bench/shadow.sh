#!/usr/bin/env bash
# Shadow evaluations per second, λ = 40 candidates × 3 actors at 256², from one run:
# CPU with 1 and 2 threads and the GPU backend (lavapipe unless a real adapter is present),
# each with and without the on-request mismatch map. Prints one JSON object per line.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p cli >/dev/null
bin=target/release/choreo
batches=${BATCHES:-20}
for mode in "" "--no-mismatch"; do
  for threads in 1 2; do
    "$bin" bench shadow --candidates 40 --actors 3 --size 256 --backend cpu --threads "$threads" --batches "$batches" $mode --json | tr -d '\n '; echo
  done
  "$bin" bench shadow --candidates 40 --actors 3 --size 256 --backend gpu --batches "${GPU_BATCHES:-3}" $mode --json | tr -d '\n '; echo
done
