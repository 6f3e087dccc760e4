//! Protocols: sequences of runs that produce the paper's observables.
//! `shear` is the single-rate measurement behind `fricjam shear`.

pub mod shear;
pub mod strain;
