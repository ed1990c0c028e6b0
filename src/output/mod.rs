//! The machine and exchange formats a schedule or a mesh is written as, and its pictures:
//! the G-code (`gcode`, with the moves between strands of `crate::motion`), the annotated
//! and core 3MF packages (`threemf`), binary STL of a placed mesh for
//! external slicers (`stl`), and the pictures and HTML preview (`render`). Every function
//! returns text or bytes; writing them to disk is `io::write_atomic`'s, and reading them
//! back is `io`'s.

mod gcode;
pub mod render;
mod stl;
mod threemf;

pub use gcode::{fmt3, gcode_text, long_strands, GcodeError};
pub use stl::stl_bytes;
pub use threemf::{annotated_3mf_bytes, core_3mf_bytes, ThreeMfWriteError, SCHEDULE_PART, SCHEDULE_REL, WP_NS};
