#!/usr/bin/env bash
# Runs every fuzz target for $1 seconds (default 600), two at a time, seeded from seeds/.
# Needs cargo-fuzz; on a stable toolchain RUSTC_BOOTSTRAP=1 enables the sanitizer flags.
set -u
cd "$(dirname "$0")"
secs=${1:-600}
export RUSTC_BOOTSTRAP=1
run() {
  mkdir -p "corpus/$1" "artifacts/$1"
  cargo fuzz run -O "$1" "corpus/$1" "seeds/$1" -- -max_total_time="$secs" -rss_limit_mb=4096 \
    -artifact_prefix="artifacts/$1/" -print_final_stats=1 > "fuzz-$1.log" 2>&1
  echo "$1 exit $?" >> fuzz-summary.log
}
rm -f fuzz-summary.log
run bvh & run asf_amc & wait
run gltf & run pose_json & wait
run stage_json & run solution_json & wait
run morph_handles & run creature_json & wait
run labels_json & run networks & wait
run curve_csv & wait
cat fuzz-summary.log
