//! wireplan's integration tests, built as one binary. Modules:
//! - `cli`: the command line on the bundled and shared meshes.
//! - `check`: `wireplan check` on hand-made schedules, one per rule, and the cross-check
//!   with tests/contract/check_plan.py (needs Python 3 with numpy; see `WIREPLAN_PYTHON`).
//! - `plan`: the planner on the paper's figures and every shared mesh, with the contract check.
//! - `prep`: mesh preparation: quads from the triangulated bunny (`info --quads`), faces
//!   from the frame samples and a grid lattice, the fandisk's base flattened and cut, and
//!   plans of prepared meshes.
//! - `readers`: every mesh reader on generated glTF/GLB, 3MF and STL exports of the quad
//!   bunny, on the frame JSON samples, and on the bad inputs in tests/data/bad/ (library
//!   errors and `wireplan info` exit codes); a mutation fuzz that no reader panics.
//! - `schema`: `schema/schedule.v1.json`, against which every plan the tests write is validated.

mod check;
mod cli;
mod plan;
mod prep;
mod readers;
mod schema;
