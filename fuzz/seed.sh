#!/usr/bin/env bash
# Copies the seed corpus from tests/data/ into fuzz/corpus/<target>/ (git-ignored): every
# good and bad file of the target's format. Safe to run again: it only adds files.
set -euo pipefail
cd "$(dirname "$0")/.."
data=tests/data
seed() { # target, then files
    local target=$1
    shift
    mkdir -p "fuzz/corpus/$target"
    for f in "$@"; do
        [ -f "$f" ] && cp -n "$f" "fuzz/corpus/$target/$(basename "$(dirname "$f")")_$(basename "$f")" 2>/dev/null || true
    done
}
shopt -s nullglob
seed read_obj "$data"/meshes/*.obj "$data"/bad/*.obj "$data"/seeds/*.obj
seed read_stl "$data"/bad/*.stl "$data"/seeds/*.stl
seed read_gltf "$data"/bad/*.gltf "$data"/bad/*.glb "$data"/seeds/*.gltf "$data"/seeds/*.glb
seed read_3mf "$data"/bad/3mf_*.3mf "$data"/seeds/*.3mf "$data"/seeds/*.model
seed read_frame "$data"/frames/*.json "$data"/bad/frame_*.json
seed read_schedule "$data"/seeds/*.plan.json "$data"/bad/sched_*.json
seed read_annotated_3mf "$data"/seeds/*.plan.3mf "$data"/seeds/*.split "$data"/bad/a3mf_*.3mf
seed simulate "$data"/seeds/*.gcode
for d in fuzz/corpus/*/; do
    echo "$(ls "$d" | wc -l) seeds in $d"
done
