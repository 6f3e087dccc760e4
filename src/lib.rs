//! fricjam: a 2D discrete-element engine for sheared frictional disks and the validation
//! harness around it (Grob, Heussinger, Zippelius, PRE 89, 050201(R), 2014).
//!
//! See ARCHITECTURE.md for where each physical concern lives.

// `!(x > 0.0)` is how inputs and the kernel reject NaN on purpose (it is true for NaN, where
// `x <= 0.0` is false), so clippy's advice to rewrite it would let NaN through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod bench;
pub mod boundary;
pub mod cli;
pub mod checkpoint;
pub mod collide;
pub mod config;
pub mod contact;
pub mod error;
pub mod forces;
pub mod integrator;
pub mod measure;
pub mod model;
pub mod neighbours;
pub mod plot;
pub mod plot_stress;
pub mod prepare;
pub mod io;
pub mod protocol;
pub mod scene;
pub mod simulation;
pub mod state;
pub mod stats;
pub mod team;
pub mod validate;
pub mod walls;

pub use error::{Error, Result};
