//! The crate's error type. Every user-facing failure names the argument, field or file at
//! fault and what would be accepted, so the CLI can print one line and exit with code 2.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum Error {
    /// A parameter outside its allowed range (CLI flag, config key, scene field).
    #[error("invalid {name} = {value}: {allowed}")]
    InvalidArgument {
        name: String,
        value: String,
        allowed: String,
    },
    /// The integration produced NaN or infinity; the run stops instead of writing garbage.
    #[error("non-finite {what} of particle {particle} (id {id}) at step {step}: the run is unstable (reduce dt or check the start configuration)")]
    NonFinite {
        step: u64,
        particle: usize,
        id: u32,
        what: &'static str,
    },
    /// A data file (scene, fixture, HDF5 run file, checkpoint) that cannot be used.
    #[error("{path}: {message}")]
    Data { path: String, message: String },
    /// A sweep ran, but some of the points it was given failed (exit code 1, not 2: the
    /// input was fine and the finished points are written).
    #[error("{failed} point(s) of this run failed ({total} in the sweep in {out}; each is listed above and in summary_failed.csv); a rerun skips them: remove a point's .failed.h5 file to run it again, or use thicker walls (stress.wall_thickness) or a smaller dt in a new output folder")]
    PointsFailed { failed: usize, total: usize, out: String },
    #[error("{0}")]
    Other(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn invalid(name: &str, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Error::InvalidArgument {
            name: name.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
    pub fn data(path: impl std::fmt::Display, message: impl Into<String>) -> Self {
        Error::Data {
            path: path.to_string(),
            message: message.into(),
        }
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Other(format!("I/O error: {e}"))
    }
}
