//! wireplan's integration tests, built as one binary. Modules:
//! - `cli`: the command line on the bundled and shared meshes.
//! - `plan`: the planner on the paper's figures and every shared mesh, with the contract check.

mod cli;
mod plan;
