//! Files: atomic writes (write to a temporary file, then rename, so a crash or a kill never
//! leaves a half-written result), provenance (git revision, [`Machine`]), and HDF5 helpers
//! shared by all writers. Every HDF5 output carries the seed, the resolved configuration, the
//! git revision and the machine as root attributes.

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
/// fricjam version, and the machine and rayon pool size of the process that wrote the file
/// (what its `wall_s` figures were timed on; a step uses at most N / 2000 of the pool's
/// threads, [`crate::forces::Execution::threads_for`]).
pub fn write_provenance(loc: &hdf5::Group, seed: u64, config_toml: &str) -> Result<()> {
    write_attr_u64(loc, "seed", seed)?;
    write_attr_str(loc, "config", config_toml)?;
    write_attr_str(loc, "git_revision", git_revision())?;
    write_attr_str(loc, "fricjam_version", env!("CARGO_PKG_VERSION"))?;
    write_attr_str(loc, "machine", &Machine::this().to_string())?;
    write_attr_u64(loc, "pool_threads", rayon::current_num_threads() as u64)
}

/// The machine a process runs on, as Linux describes it. Speed figures from different machines
/// do not compare: the engine's one thread ran at about half the speed on the twenty-fifth
/// session's Zen 1 as on the twenty-third's (README, "Speed"), so every bench output and every
/// HDF5 output (whose points and rates carry `wall_s`) names its machine.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Machine {
    /// The first `model name` of /proc/cpuinfo, with its `cpu family` and `model` numbers
    /// where given (x86); None where /proc/cpuinfo has no model name.
    pub cpu: Option<String>,
    pub logical_cpus: usize,
    /// CPU 0's data and unified caches from sysfs, as level and size: "L1d 32K", "L2 512K".
    pub caches: Vec<String>,
}

impl Machine {
    /// This machine, read once a process (every output file names it); what Linux does not
    /// say is left out, never guessed.
    pub fn this() -> &'static Machine {
        static THIS: std::sync::OnceLock<Machine> = std::sync::OnceLock::new();
        THIS.get_or_init(|| {
            let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
            Machine {
                cpu: cpu_of(&info),
                logical_cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
                caches: (0..8).map_while(|k| cache_of(&Path::new("/sys/devices/system/cpu/cpu0/cache").join(format!("index{k}")))).flatten().collect(),
            }
        })
    }

    /// The size of the highest level of cache in [`Machine::caches`], in bytes; None where
    /// sysfs gives none, or not its size.
    pub fn last_level_cache_bytes(&self) -> Option<usize> {
        let level = |c: &&String| c.strip_prefix('L')?.split_once(' ')?.0.trim_end_matches('d').parse::<u32>().ok();
        let last = self.caches.iter().filter(|c| level(c).is_some()).max_by_key(|c| level(c))?;
        let size = last.split_once(' ')?.1;
        let (digits, unit) = match size.strip_suffix('K') {
            Some(d) => (d, 1 << 10),
            None => size.strip_suffix('M').map_or((size, 1), |d| (d, 1 << 20)),
        };
        Some(digits.parse::<usize>().ok()? * unit)
    }
}

impl std::fmt::Display for Machine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}, {} logical CPUs", self.cpu.as_deref().unwrap_or("CPU model not given by /proc/cpuinfo"), self.logical_cpus)?;
        if !self.caches.is_empty() {
            write!(f, ", caches {}", self.caches.join(", "))?;
        }
        Ok(())
    }
}

/// The first model name of a /proc/cpuinfo text, with its family and model numbers.
pub fn cpu_of(cpuinfo: &str) -> Option<String> {
    let field = |key: &str| {
        cpuinfo.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == key).then(|| v.trim().to_string())
        })
    };
    let name = field("model name")?;
    Some(match (field("cpu family"), field("model")) {
        (Some(family), Some(model)) => format!("{name} (family {family}, model {model})"),
        _ => name,
    })
}

/// One sysfs cache directory as "L<level><d for data> <size>"; Some(None) for an instruction
/// cache, None where the directory is missing (the end of the list).
fn cache_of(dir: &Path) -> Option<Option<String>> {
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).ok().map(|s| s.trim().to_string());
    let (level, kind) = (read("level")?, read("type")?);
    let size = read("size").unwrap_or_else(|| "size not given".into());
    Some(match kind.as_str() {
        "Instruction" => None,
        "Data" => Some(format!("L{level}d {size}")),
        _ => Some(format!("L{level} {size}")),
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_of_takes_the_first_model_name_with_its_family_and_model() {
        let x86 = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 23\nmodel\t\t: 1\nmodel name\t: AMD EPYC\n\nprocessor\t: 1\nmodel name\t: other\n";
        assert_eq!(cpu_of(x86).as_deref(), Some("AMD EPYC (family 23, model 1)"));
        assert_eq!(cpu_of("model name\t: Some CPU\n").as_deref(), Some("Some CPU"));
        // an aarch64 /proc/cpuinfo has no model name: nothing is made up
        assert_eq!(cpu_of("processor\t: 0\nBogoMIPS\t: 50.00\nCPU part\t: 0xd0c\n"), None);
    }

    #[test]
    fn the_last_level_cache_is_the_highest_level_listed() {
        let machine = |caches: &[&str]| Machine { cpu: None, logical_cpus: 2, caches: caches.iter().map(|c| c.to_string()).collect() };
        // a larger L2 than the L3 (as no machine has) to show that the level decides
        assert_eq!(machine(&["L1d 48K", "L3 32768K", "L2 65536K"]).last_level_cache_bytes(), Some(32 << 20));
        assert_eq!(machine(&["L1d 32K", "L2 2M"]).last_level_cache_bytes(), Some(2 << 20));
        // an L2 of unknown size: not the L1's size instead
        assert_eq!(machine(&["L1d 32K", "L2 size not given"]).last_level_cache_bytes(), None);
        assert_eq!(machine(&[]).last_level_cache_bytes(), None);
    }
}
