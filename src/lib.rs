//! wireplan plans wireframe prints for 5-axis (5DOF) printers, after Wu et al., "Printing
//! Arbitrary Meshes with a 5DOF Wireframe Printer" (SIGGRAPH 2016).
//!
//! The pipeline, one module per stage (see ARCHITECTURE.md):
//!
//! ```text
//! io::read_mesh ─▶ RawMesh ─▶ WireMesh::try_new ─▶ place ─▶ collide ─▶ plan ─▶ Schedule
//!                                  (prep: quads, faces)  (prep: cut, flatten)
//!                                                                              │
//!                                                          check (independent) ◀┘
//! ```
//!
//! `compare` sets the plan beside the `baseline`s (breadth-first, ascending height, a
//! fixed On-the-Fly-Print-style order, WirePrint-style slicing) with `depict`'s measures.
//!
//! ```
//! use wireplan::{Printer, WireMesh, RawMesh};
//! use glam::DVec3;
//! let raw = RawMesh {
//!     positions: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
//!     faces: vec![vec![0, 2, 1], vec![0, 1, 3], vec![1, 2, 3], vec![2, 0, 3]],
//!     ..RawMesh::default()
//! };
//! let (mesh, warnings) = WireMesh::try_new(raw)?;
//! assert_eq!(mesh.edges().len(), 6);
//! assert!(warnings.is_empty());
//! assert_eq!(Printer::default().orientations().len(), 305);
//! # Ok::<(), wireplan::MeshError>(())
//! ```

#![warn(missing_docs)]

pub mod baseline;
pub mod check;
pub mod collide;
pub mod compare;
pub mod depict;
pub mod generate;
pub mod geom;
pub mod io;
pub mod machine;
pub mod motion;
pub mod mesh;
pub mod pipeline;
pub mod output;
pub mod place;
pub mod plan;
pub mod prep;
pub mod printer;
pub mod recover;
pub mod report;
pub mod schedule;
pub mod simulate;
pub mod stiffness;
pub mod tolerance;
#[cfg(test)]
mod testutil;

pub use check::{check_schedule, CheckReport, Violation, ViolationKind};
pub use mesh::{EdgeId, MeshError, RawMesh, VertexId, Warning, WarningKind, WireMesh};
pub use place::{place, PlaceOptions, Placement, UpAxis};
pub use printer::{Orientations, Printer};
pub use schedule::{Schedule, Status, Step};
