//! Files: atomic writes (write to a temporary file, then rename, so a crash or a kill never
//! leaves a half-written result), provenance (git revision), and HDF5 helpers shared by all
//! writers. Every HDF5 output carries the seed, the resolved configuration and the git
//! revision as root attributes.

use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Who writes a file, which decides its temporary file ([`temporary_path`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Writers {
    /// One process at a time: `DIR/.NAME.tmp`, so a killed run's half-written temporary file
    /// is taken over (and renamed away) by the next write of that file.
    One,
    /// Shards of one sweep at once (`fricjam stress --points K/M`: the config and the
    /// summaries): `DIR/.NAME.PID.tmp`, private to the process, so that each rename installs
    /// one complete file.
    Shards,
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically_by(path, bytes, Writers::One)
}

/// [`write_atomically`] for a file that `writers` may write at the same time.
pub fn write_atomically_by(path: &Path, bytes: &[u8], writers: Writers) -> Result<()> {
    let tmp = temporary_path(path, writers);
    std::fs::write(&tmp, bytes).map_err(|e| Error::data(tmp.display(), format!("cannot write: {e}")))?;
    std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(|e| Error::data(tmp.display(), format!("cannot sync: {e}")))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::data(path.display(), format!("cannot rename into place: {e}")))
}

/// The temporary file beside `path` (see [`Writers`]).
pub fn temporary_path(path: &Path, writers: Writers) -> PathBuf {
    let name = path.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    match writers {
        Writers::One => path.with_file_name(format!(".{name}.tmp")),
        Writers::Shards => path.with_file_name(format!(".{name}.{}.tmp", std::process::id())),
    }
}

/// The git revision of the source this binary was built from (set by build.rs), with
/// "-dirty" when the tree had uncommitted changes.
pub fn git_revision() -> &'static str {
    env!("FRICJAM_GIT_REVISION")
}

/// Write an HDF5 file through a temporary file and a rename: `fill` writes the content, every
/// handle it opens is dropped when it returns, then the file is flushed, closed and renamed
/// into place. A kill at any moment leaves either the old file or the new one.
pub fn write_h5_atomically(path: &Path, fill: impl FnOnce(&hdf5::Group) -> Result<()>) -> Result<()> {
    write_h5_atomically_by(path, Writers::One, fill)
}

/// [`write_h5_atomically`] for a file that `writers` may write at the same time.
pub fn write_h5_atomically_by(path: &Path, writers: Writers, fill: impl FnOnce(&hdf5::Group) -> Result<()>) -> Result<()> {
    let tmp = temporary_path(path, writers);
    {
        let file = hdf5::File::create(&tmp).map_err(|e| Error::data(tmp.display(), format!("cannot create HDF5 file: {e}")))?;
        fill(&file)?;
        file.flush().map_err(|e| Error::data(tmp.display(), format!("cannot flush HDF5 file: {e}")))?;
        file.close().map_err(|e| Error::data(tmp.display(), format!("cannot close HDF5 file: {e}")))?;
    }
    // the data must be on disk before the rename makes it the current file
    std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(|e| Error::data(tmp.display(), format!("cannot sync: {e}")))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::data(path.display(), format!("cannot rename into place: {e}")))
}

/// Open an HDF5 file for reading; a file locked by another process (HDF5 returns EAGAIN) is
/// retried for up to 10 s, since outputs are only ever replaced by rename.
pub fn open_h5(path: &Path) -> Result<hdf5::File> {
    let mut tries = 0;
    loop {
        match hdf5::File::open(path) {
            Ok(f) => return Ok(f),
            Err(e) if tries < 100 && e.to_string().contains("unable to lock file") => {
                tries += 1;
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            Err(e) => return Err(Error::data(path.display(), format!("cannot open: {e}"))),
        }
    }
}

pub fn h5err(context: &str) -> impl Fn(hdf5::Error) -> Error + '_ {
    move |e| Error::Other(format!("HDF5 ({context}): {e}"))
}

/// Root attributes every output carries: seed, resolved configuration (TOML), git revision,
/// fricjam version.
pub fn write_provenance(loc: &hdf5::Group, seed: u64, config_toml: &str) -> Result<()> {
    write_attr_u64(loc, "seed", seed)?;
    write_attr_str(loc, "config", config_toml)?;
    write_attr_str(loc, "git_revision", git_revision())?;
    write_attr_str(loc, "fricjam_version", env!("CARGO_PKG_VERSION"))
}

pub fn write_attr_str(loc: &hdf5::Group, name: &str, value: &str) -> Result<()> {
    let v: hdf5::types::VarLenUnicode = value
        .parse()
        .map_err(|e| Error::Other(format!("attribute {name}: {e:?}")))?;
    loc.new_attr::<hdf5::types::VarLenUnicode>()
        .create(name)
        .and_then(|a| a.write_scalar(&v))
        .map_err(h5err(name))
}

pub fn write_attr_f64(loc: &hdf5::Group, name: &str, value: f64) -> Result<()> {
    loc.new_attr::<f64>().create(name).and_then(|a| a.write_scalar(&value)).map_err(h5err(name))
}

pub fn write_attr_u64(loc: &hdf5::Group, name: &str, value: u64) -> Result<()> {
    loc.new_attr::<u64>().create(name).and_then(|a| a.write_scalar(&value)).map_err(h5err(name))
}

/// A 1-D f64 dataset.
pub fn write_f64(loc: &hdf5::Group, name: &str, data: &[f64]) -> Result<()> {
    loc.new_dataset::<f64>()
        .shape([data.len()])
        .create(name)
        .and_then(|d| d.write(data))
        .map_err(h5err(name))
}

/// A 2-D f64 dataset of `rows` x `cols`, row-major.
pub fn write_f64_2d(loc: &hdf5::Group, name: &str, rows: usize, cols: usize, data: &[f64]) -> Result<()> {
    assert_eq!(data.len(), rows * cols);
    loc.new_dataset::<f64>()
        .shape([rows, cols])
        .create(name)
        .and_then(|d| d.write_raw(data))
        .map_err(h5err(name))
}

pub fn read_f64(loc: &hdf5::Group, name: &str, file: &Path) -> Result<Vec<f64>> {
    loc.dataset(name)
        .and_then(|d| d.read_raw::<f64>())
        .map_err(|e| Error::data(file.display(), format!("dataset {name}: {e}")))
}

/// A scalar attribute, with an error that names the file and the attribute.
fn read_attr_scalar<T: hdf5::H5Type>(loc: &hdf5::Group, name: &str, file: &Path) -> Result<T> {
    loc.attr(name)
        .and_then(|a| a.read_scalar::<T>())
        .map_err(|e| Error::data(file.display(), format!("attribute {name}: {e}")))
}

pub fn read_attr_str(loc: &hdf5::Group, name: &str, file: &Path) -> Result<String> {
    read_attr_scalar::<hdf5::types::VarLenUnicode>(loc, name, file).map(|v| v.as_str().to_string())
}

pub fn read_attr_f64(loc: &hdf5::Group, name: &str, file: &Path) -> Result<f64> {
    read_attr_scalar(loc, name, file)
}

pub fn read_attr_u64(loc: &hdf5::Group, name: &str, file: &Path) -> Result<u64> {
    read_attr_scalar(loc, name, file)
}
