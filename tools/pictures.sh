#!/usr/bin/env bash
# Writes the README's pictures of the bundled example into docs/pictures/ (order.png,
# levels.png, preview.png, wireprint.png): the tests in tests/pictures.rs make them, and
# without WIREPLAN_WRITE_PICTURES=1 (every `cargo test`) compare them with the committed
# ones, so a change to the planner or the renderer that moves a picture fails until this
# script is run again. Needs headless Chromium for preview.png (WIREPLAN_CHROMIUM, default
# `chromium`).
set -euo pipefail
cd "$(dirname "$0")/.."
WIREPLAN_WRITE_PICTURES=1 cargo test --release --test integration pictures:: -- --test-threads=1
ls -l docs/pictures/*.png
