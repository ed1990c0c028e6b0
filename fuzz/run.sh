#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 30) each, one after the other, on the seed
# corpus (fuzz/seed.sh), and fails if any target crashes. The stable toolchain needs
# RUSTC_BOOTSTRAP=1 for cargo-fuzz's nightly flags (see fuzz/README.md).
#
#   fuzz/run.sh [SECONDS] [TARGET...]
#
# Environment: FUZZ_SANITIZER (default `address`; `none` builds faster and runs faster),
# CARGO_TARGET_DIR (where to build; .ci/run keeps it outside the clone).
set -euo pipefail
cd "$(dirname "$0")"
secs=${1:-30}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(read_obj read_stl read_gltf read_3mf read_frame read_schedule read_annotated_3mf)
fi
export RUSTC_BOOTSTRAP=1
# One thread for the collision graph of the tiny meshes the targets plan: a pool of
# threads costs more than it saves there, and libFuzzer runs one input at a time.
export RAYON_NUM_THREADS=1
sanitizer=${FUZZ_SANITIZER:-address}
./seed.sh >/dev/null
log=$(mktemp)
trap 'rm -f "$log"' EXIT
failed=()
for t in "${targets[@]}"; do
    echo "== $t: ${secs} s (sanitizer $sanitizer)"
    # -timeout: one input taking longer than 10 s counts as a crash (a hang).
    if cargo fuzz run --sanitizer "$sanitizer" "$t" "corpus/$t" -- \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
        rc=0
    else
        rc=$?
    fi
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
