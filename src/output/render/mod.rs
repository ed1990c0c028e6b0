//! Pictures of a schedule: the print order in grey with strip boundaries thick (the
//! paper's Figure 10), the peeling levels as a colour map (Figure 6), unprinted edges in
//! red, as SVG text or PNG bytes from one orthographic, depth-sorted scene; and a
//! self-contained HTML preview that plays the print order. Builds text and bytes; writes
//! no files.

pub mod compliance;
pub mod html;
mod png;
mod scene;
mod svg;

pub use html::render_html;
pub use png::render_png;
pub use compliance::{compliance_rgb, node_compliance, NodeCompliance, COMPLIANCE_RAMP};
pub use scene::{scene, Colouring, Dot, Label, Scene, Segment, View};
pub use svg::render_svg;

/// Why a picture cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum RenderError {
    /// The picture size is outside what the renderers accept.
    #[error("picture size {width}x{height} is outside 16x16 to 8192x8192")]
    Size { width: u32, height: u32 },
    /// The camera angles are not finite numbers.
    #[error("camera angles must be finite numbers")]
    Camera,
    /// The schedule's indices or numbers are invalid.
    #[error("{0}")]
    Schedule(#[from] crate::schedule::ScheduleError),
    /// Colouring by compliance, and the schedule has no `stiffness` figures.
    #[error("the plan has no stiffness figures to colour the nodes by: plan it with `--stiffness report` (or `order`)")]
    NoStiffness,
    /// The schedule's `stiffness` figures do not fit its steps.
    #[error("{0}")]
    Stiffness(String),
    /// The PNG encoder or the JSON serialiser failed.
    #[error("cannot encode: {0}")]
    Encode(String),
}
