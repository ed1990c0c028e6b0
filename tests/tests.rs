//! wireplan's integration tests, built as one binary. Modules:
//! - `cli`: the command line on the bundled and shared meshes.

mod cli;
