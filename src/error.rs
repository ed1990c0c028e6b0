//! The library's error type: one variant per stage, each wrapping that stage's own error.
//! Builds no messages of its own beyond naming the stage.

use crate::io::ReadError;
use crate::mesh::MeshError;
use crate::place::PlaceError;
use crate::prep::PrepError;
use crate::printer::PrinterError;
use crate::schedule::ScheduleError;

/// Any error wireplan's library returns.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or writing a file.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The mesh read is not a valid wire mesh.
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
    /// Placement into the printing frame failed.
    #[error("placement: {0}")]
    Place(#[from] PlaceError),
    /// Preparing the mesh (quads, faces, base) failed.
    #[error("mesh preparation: {0}")]
    Prep(#[from] PrepError),
    /// The printer profile is invalid.
    #[error("printer profile: {0}")]
    Printer(#[from] PrinterError),
    /// A schedule document is invalid.
    #[error("schedule: {0}")]
    Schedule(#[from] ScheduleError),
    /// The run was interrupted (Ctrl-C) before it finished.
    #[error("interrupted")]
    Interrupted,
}
