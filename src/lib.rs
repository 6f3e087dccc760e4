//! fricjam: a 2D discrete-element engine for sheared frictional disks and the validation
//! harness around it (Grob, Heussinger, Zippelius, PRE 89, 050201(R), 2014).
//!
//! See ARCHITECTURE.md for where each physical concern lives.

pub mod analysis;
pub mod cli;
pub mod model;
pub mod plot;
