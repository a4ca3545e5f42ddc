#!/usr/bin/env bash
# Times the README's main command (issue 5, item 7: under 2 minutes on the 2-core machine):
# `guider study` from an empty folder (simulation included) and again with the trials cached.
# Usage: scripts/time_study.sh   (builds the release binary first; the build is not timed)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
start=$(date +%s.%N)
./target/release/guider study --out "$dir" > /dev/null
mid=$(date +%s.%N)
./target/release/guider study --out "$dir" > /dev/null
end=$(date +%s.%N)
echo "guider study, from scratch: $(echo "$mid - $start" | bc) s"
echo "guider study, trials cached: $(echo "$end - $mid" | bc) s"
