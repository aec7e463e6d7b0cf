#!/usr/bin/env bash
# Runs every fuzz target in turn (or those named in FUZZ_TARGETS) for FUZZ_SECONDS each (default 600) on
# fuzz/corpus/NAME/, with libFuzzer's memory limits, then prints a summary. The first crash, out-of-memory
# or timeout stops it, naming the reproducer libFuzzer wrote under fuzz/artifacts/NAME/. Logs go to
# fuzz/target/logs/NAME.log. Needs nightly and cargo-fuzz (`make fuzz` installs it); seed first (seed.sh).
set -uo pipefail

cd "$(dirname "$0")"
fuzz=$(pwd)
cargo=${FUZZ_CARGO:-cargo +nightly}
seconds=${FUZZ_SECONDS:-600}
targets=${FUZZ_TARGETS:-$($cargo fuzz list)}
mkdir -p target/logs

# Inputs up to this many bytes: a WAV or a survey of a fair size, a decode window of 64k samples.
max_len() {
    case $1 in
    wav | survey_load | survey_split | survey_file) echo 1048576 ;;
    beacon_id) echo 64 ;;
    *) echo 262144 ;;
    esac
}

$cargo fuzz build || exit 1
summary=()
for t in $targets; do
    log=target/logs/$t.log
    dict=()
    [ -f "dict/$t.dict" ] && dict=("-dict=$fuzz/dict/$t.dict")
    mkdir -p "corpus/$t"
    echo "fuzzing $t for $seconds s (log: fuzz/$log)"
    $cargo fuzz run "$t" -- -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 \
        -max_len="$(max_len "$t")" -timeout=30 -print_final_stats=1 "${dict[@]}" >"$log" 2>&1
    rc=$?
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    if [ $rc -ne 0 ]; then
        artifact=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
        grep -m1 -A3 -E "panicked at|ERROR: libFuzzer|SUMMARY" "$log" | sed 's/^/    /'
        echo
        echo "FUZZ FAILURE in target $t (exit $rc): the reproducer is ${artifact:-not written; see fuzz/$log}"
        if [ -n "$artifact" ]; then
            echo "  replay:   cd fuzz && $cargo fuzz run $t $artifact"
            echo "  minimize: cd fuzz && $cargo fuzz tmin $t $artifact"
            echo "  then copy it to fuzz/regressions/$t/ under a name that says what it is."
        fi
        exit 1
    fi
    summary+=("$(printf '%-14s %10s runs %8s exec/s  %s' "$t" "${runs:-?}" "${rate:-?}" "${cov:-}")")
done
echo
echo "fuzzing done, $seconds s a target, no crash:"
printf '  %s\n' "${summary[@]}"
