#!/usr/bin/env bash
# Coverage-guided fuzzing of guider's readers with cargo-afl (issue 17, point 4;
# docs/reliability.md, "Fuzzing"). A development-session tool: never run by .ci/run.
#
# usage: scripts/fuzz.sh [SECONDS] [TARGET...]
#   SECONDS  how long each campaign runs (afl-fuzz -V); default 600
#   TARGET   map csv camera_info pose depth_png rgb_png objects mcap rosbag2 config; default all,
#            one after the other
#
# Needs `cargo install cargo-afl --locked` and `cargo afl config --build` once. Builds fuzz/ with
# `cargo afl build --features config` (-j1, nice 19), then runs one afl-fuzz at a time (nice 19)
# with a 1000 ms time limit and a 2048 MB memory limit per input (-t, -m), so that a hang or a
# blow-up is a finding like a crash. Each campaign starts from fuzz/corpus/TARGET and writes into
# $AFL_OUT/TARGET (default /tmp/afl-out); its execs_done and edges_found are printed from
# fuzzer_stats at the end. Findings land in $AFL_OUT/TARGET/default/{crashes,hangs}: minimise
# each with `cargo afl tmin -m 2048 -t 1000 -i FILE -o fuzz/crashes/TARGET/NAME -- fuzz/target/debug/TARGET`,
# fix the reader, and `cargo test --test it -- fuzz_corpus` replays it from then on.
set -euo pipefail

secs=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(map csv camera_info pose depth_png rgb_png objects mcap rosbag2 config)
out=${AFL_OUT:-/tmp/afl-out}

cd "$(dirname "$0")/../fuzz"
nice -n 19 cargo afl build -j1 --features config

export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1
for t in "${targets[@]}"; do
    # The targets' scratch files (fuzz/src/targets.rs) go into a folder of this campaign.
    scratch=$(mktemp -d)
    rm -rf "${out:?}/$t"
    mkdir -p "$out/$t"
    TMPDIR=$scratch nice -n 19 cargo afl fuzz -i "corpus/$t" -o "$out/$t" -t 1000 -m 2048 \
        -V "$secs" "target/debug/$t" >"$out/$t.log" 2>&1 || true
    rm -rf "$scratch"
    stats=$out/$t/default/fuzzer_stats
    printf '%-12s execs_done %s edges_found %s saved_crashes %s saved_hangs %s\n' "$t" \
        "$(awk -F' *: *' '$1=="execs_done"{print $2}' "$stats")" \
        "$(awk -F' *: *' '$1=="edges_found"{print $2}' "$stats")" \
        "$(awk -F' *: *' '$1=="saved_crashes"{print $2}' "$stats")" \
        "$(awk -F' *: *' '$1=="saved_hangs"{print $2}' "$stats")"
done
