//! wireplan's integration tests, built as one binary. Modules:
//! - `cli`: the command line on the bundled and shared meshes.
//! - `check`: `wireplan check` on hand-made schedules, one per rule, and the cross-check
//!   with tests/contract/check_plan.py (needs Python 3 with numpy; see `WIREPLAN_PYTHON`).

mod check;
mod cli;
