//! Protocols: sequences of runs that produce the paper's observables.
//! `shear` is the single-rate measurement behind `fricjam shear`; `stress` the
//! stress-controlled runs between rough walls and their sweeps behind `fricjam stress`.

pub mod shear;
pub mod strain;
pub mod stress;
