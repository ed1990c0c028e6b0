#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 30) each, one after the other, on the seed
# corpus (fuzz/seed.sh), and fails if any target crashes. The stable toolchain needs
# RUSTC_BOOTSTRAP=1 for cargo-fuzz's nightly flags (see fuzz/README.md).
#
#   fuzz/run.sh [SECONDS] [TARGET...]
#
# Environment: FUZZ_SANITIZER (default `address`; `none` builds faster and runs faster),
# FUZZ_JOBS (targets run at once, default 1), CARGO_TARGET_DIR (where to build; .ci/run
# keeps it outside the clone).
set -euo pipefail
cd "$(dirname "$0")"
secs=${1:-30}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(read_obj read_stl read_gltf read_3mf read_frame read_schedule read_annotated_3mf simulate)
fi
export RUSTC_BOOTSTRAP=1
# One thread for the collision graph of the tiny meshes the targets plan: a pool of
# threads costs more than it saves there, and libFuzzer runs one input at a time.
export RAYON_NUM_THREADS=1
sanitizer=${FUZZ_SANITIZER:-address}
./seed.sh >/dev/null
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
# FUZZ_JOBS targets at a time (default 1; .ci/run sets its own). The build comes first,
# once, so the parallel runs only run.
jobs=${FUZZ_JOBS:-1}
cargo fuzz build --sanitizer "$sanitizer" >/dev/null 2>"$logs/build" || { cat "$logs/build"; exit 1; }
run_one() {
    local t=$1 log=$logs/$1
    # -timeout: one input taking longer than 10 s counts as a crash (a hang).
    if cargo fuzz run --sanitizer "$sanitizer" "$t" "corpus/$t" -- \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
        echo 0 >"$log.rc"
    else
        echo $? >"$log.rc"
    fi
}
running=0
for t in "${targets[@]}"; do
    run_one "$t" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then
        wait -n || true
        running=$((running - 1))
    fi
done
wait
failed=()
for t in "${targets[@]}"; do
    log=$logs/$t
    rc=$(cat "$log.rc")
    echo "== $t: ${secs} s (sanitizer $sanitizer)"
    # The final lines: executions, speed, memory; on a crash the message and the artifact.
    grep -E '^(#[0-9]+ +DONE|Done [0-9]+ runs|stat::number_of_executed_units|stat::average_exec_per_sec|stat::peak_rss_mb|thread .* panicked|SUMMARY|==[0-9]+==ERROR|.*(deadly signal|Test unit written))' "$log" || true
    if [ "$rc" -ne 0 ]; then
        grep -E '^error' "$log" | head -n 20 || true
        echo "== $t: FAILED with exit code $rc (artifacts in fuzz/artifacts/$t/)"
        failed+=("$t")
    fi
done
if [ ${#failed[@]} -gt 0 ]; then
    echo "failed targets: ${failed[*]}"
fi
echo "fuzz: $((${#targets[@]} - ${#failed[@]})) passed, ${#failed[@]} failed"
[ ${#failed[@]} -eq 0 ]
