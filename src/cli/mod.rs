//! The binary's own modules: the flags (`args`) and the progress bar (`progress`).
//! Not part of the library.

pub mod args;
pub mod progress;
