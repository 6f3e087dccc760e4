//! Run configuration: a versioned TOML file (or an embedded preset) that fixes everything a
//! run does. Unknown keys and wrong types are rejected by serde with the key's name; values
//! out of range by [`RunConfig::validate`], which names the key and the allowed range. The
//! resolved configuration (defaults filled in) is written into every output file.

use crate::contact::ContactLaw;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The configuration format version this build reads.
pub const CONFIG_VERSION: u32 = 1;

/// Presets shipped in the binary: name, TOML text.
pub const PRESETS: &[(&str, &str)] = &[
    ("quick", include_str!("../presets/quick.toml")),
    ("paper-fig1", include_str!("../presets/paper-fig1.toml")),
    ("paper-hysteresis", include_str!("../presets/paper-hysteresis.toml")),
    ("paper-fig3", include_str!("../presets/paper-fig3.toml")),
    ("paper-fig4", include_str!("../presets/paper-fig4.toml")),
    ("quick-stress", include_str!("../presets/quick-stress.toml")),
];

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub version: u32,
    pub kind: RunKind,
    /// The one master seed: preparation of packing fraction k uses seed + k.
    pub seed: u64,
    pub system: SystemConfig,
    #[serde(default)]
    pub contact: ContactLaw,
    #[serde(default)]
    pub integration: IntegrationConfig,
    pub strain: Option<StrainConfig>,
    /// The stress-controlled protocol (kind = "stress"), see [`crate::protocol::stress`].
    pub stress: Option<crate::protocol::stress::StressProtocol>,
    #[serde(default)]
    pub output: OutputConfig,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum RunKind {
    /// Strain-controlled sweeps under Lees-Edwards shear (flow curves, hysteresis).
    Strain,
    /// Stress-controlled shear between rough walls (jamming time, phase diagram).
    Stress,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SystemConfig {
    /// Number of disks, a multiple of 4 (the paper's four diameters in equal numbers).
    pub n: usize,
    /// Packing fractions, each run as its own sweep.
    pub phi: Vec<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntegrationConfig {
    /// Time step: 0.05 = 0.3 m_t/gamma_t (see README, "Time step").
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Verlet skin (see README, "Time step and skin").
    #[serde(default = "default_skin")]
    pub skin: f64,
}

fn default_dt() -> f64 {
    crate::protocol::shear::DEFAULT_DT
}
fn default_skin() -> f64 {
    crate::simulation::DEFAULT_SKIN
}

impl Default for IntegrationConfig {
    fn default() -> Self {
        IntegrationConfig {
            dt: default_dt(),
            skin: default_skin(),
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Sweep {
    /// From rate_max down to rate_min.
    Down,
    /// Down, then back up to rate_max (the hysteresis protocol).
    DownUp,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StrainConfig {
    pub rate_max: f64,
    pub rate_min: f64,
    /// Log-spaced rates per decade.
    pub rates_per_decade: u32,
    pub sweep: Sweep,
    /// Strain waited for transients at each rate (SPEC 3: 0.5 T = strain 1).
    #[serde(default = "default_wait")]
    pub wait_strain: f64,
    /// Strain measured over at each rate (SPEC 3: T = strain 2).
    #[serde(default = "default_measure")]
    pub measure_strain: f64,
    /// Samples of the time series per rate (the measuring window is cut into this many).
    #[serde(default = "default_samples")]
    pub samples_per_rate: u64,
    /// Blocks for standard errors (SPEC 7: at least 20).
    #[serde(default = "default_blocks")]
    pub blocks: usize,
    /// Bins of the velocity profile v_x(y).
    #[serde(default = "default_bins")]
    pub profile_bins: usize,
    /// Shift velocities to the new streaming profile at a rate change (SPEC 3). Off only to
    /// demonstrate the shock it prevents.
    #[serde(default = "default_true")]
    pub shift_velocities: bool,
    /// Write a checkpoint every this many steps inside a rate (and always at a rate's end).
    #[serde(default = "default_checkpoint")]
    pub checkpoint_every_steps: u64,
}

fn default_wait() -> f64 {
    1.0
}
fn default_measure() -> f64 {
    2.0
}
fn default_samples() -> u64 {
    1000
}
fn default_blocks() -> usize {
    20
}
fn default_bins() -> usize {
    20
}
fn default_true() -> bool {
    true
}
fn default_checkpoint() -> u64 {
    200_000
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Write a particle snapshot (H5MD layout) at the end of every rate.
    #[serde(default)]
    pub snapshots: bool,
}

impl RunConfig {
    /// Parse and validate TOML text; `origin` names the file or preset in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<RunConfig> {
        let cfg: RunConfig = toml::from_str(text).map_err(|e| Error::data(origin, format!("invalid configuration: {}", e.message().trim()).to_string() + &span_hint(text, e.span())))?;
        cfg.validate().map_err(|e| Error::data(origin, e.to_string()))?;
        Ok(cfg)
    }

    /// A preset name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<RunConfig> {
        if let Some((_, text)) = PRESETS.iter().find(|(n, _)| *n == name_or_path) {
            return RunConfig::from_toml(text, &format!("preset {name_or_path}"));
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            let names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
            return Err(Error::invalid(
                "CONFIG",
                name_or_path,
                format!("must be a TOML file or a preset ({})", names.join(", ")),
            ));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::data(path.display(), format!("cannot read: {e}")))?;
        RunConfig::from_toml(&text, &path.display().to_string())
    }

    /// The resolved configuration (all defaults filled in) as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise configuration: {e}"))
    }

    pub fn validate(&self) -> Result<()> {
        if self.version != CONFIG_VERSION {
            return Err(Error::invalid("version", self.version, format!("this fricjam reads version {CONFIG_VERSION}")));
        }
        crate::prepare::paper_diameters(self.system.n).map_err(|_| {
            Error::invalid("system.n", self.system.n, "must be a positive multiple of 4 (four diameters in equal numbers)")
        })?;
        if self.system.phi.is_empty() {
            return Err(Error::invalid("system.phi", "[]", "list at least one packing fraction"));
        }
        for &phi in &self.system.phi {
            crate::prepare::check_phi(phi).map_err(|_| {
                Error::invalid("system.phi", phi, format!("each must be in (0, {:.4})", crate::prepare::MAX_PACKING_FRACTION))
            })?;
        }
        let c = &self.contact;
        for (key, v) in [("contact.kn", c.kn), ("contact.kt", c.kt), ("contact.gamma_n", c.gamma_n), ("contact.gamma_t", c.gamma_t), ("contact.mu", c.mu)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::invalid(key, v, "must be finite and >= 0"));
            }
        }
        if !(c.kn > 0.0) {
            return Err(Error::invalid("contact.kn", c.kn, "must be > 0"));
        }
        if !(self.integration.skin > 0.0 && self.integration.skin <= 1.0) {
            return Err(Error::invalid("integration.skin", self.integration.skin, "must be in (0, 1]"));
        }
        let diameters = crate::prepare::PAPER_DIAMETERS;
        let probe = crate::state::Particles::from_positions(vec![0.0; 4], vec![0.0; 4], &diameters);
        crate::simulation::check_time_step(c, &probe, self.integration.dt).map_err(|e| match e {
            Error::InvalidArgument { value, allowed, .. } => Error::InvalidArgument { name: "integration.dt".into(), value, allowed },
            other => other,
        })?;
        match self.kind {
            RunKind::Strain => match &self.strain {
                None => Err(Error::invalid("strain", "missing", "kind = \"strain\" needs a [strain] section")),
                Some(s) => s.validate(),
            },
            RunKind::Stress => match &self.stress {
                None => Err(Error::invalid("stress", "missing", "kind = \"stress\" needs a [stress] section")),
                Some(s) => s.validate_for(self.system.n, &self.system.phi),
            },
        }
    }
}

impl StrainConfig {
    pub fn validate(&self) -> Result<()> {
        if !(self.rate_max > 0.0 && self.rate_max <= 1.0) {
            return Err(Error::invalid("strain.rate_max", self.rate_max, "must be in (0, 1]"));
        }
        if !(self.rate_min > 0.0 && self.rate_min <= self.rate_max) {
            return Err(Error::invalid("strain.rate_min", self.rate_min, format!("must be in (0, rate_max = {}]", self.rate_max)));
        }
        if !(1..=100).contains(&self.rates_per_decade) {
            return Err(Error::invalid("strain.rates_per_decade", self.rates_per_decade, "must be in 1..=100"));
        }
        if !(self.wait_strain >= 0.0 && self.wait_strain.is_finite()) {
            return Err(Error::invalid("strain.wait_strain", self.wait_strain, "must be >= 0"));
        }
        if !(self.measure_strain > 0.0 && self.measure_strain.is_finite()) {
            return Err(Error::invalid("strain.measure_strain", self.measure_strain, "must be > 0"));
        }
        if self.blocks < 20 {
            return Err(Error::invalid("strain.blocks", self.blocks, "must be >= 20 (SPEC 7: standard errors from at least 20 blocks)"));
        }
        if self.samples_per_rate < 2 * self.blocks as u64 {
            return Err(Error::invalid("strain.samples_per_rate", self.samples_per_rate, format!("must be >= 2 x blocks = {}", 2 * self.blocks)));
        }
        if !(1..=1000).contains(&self.profile_bins) {
            return Err(Error::invalid("strain.profile_bins", self.profile_bins, "must be in 1..=1000"));
        }
        if self.checkpoint_every_steps == 0 {
            return Err(Error::invalid("strain.checkpoint_every_steps", 0, "must be >= 1"));
        }
        Ok(())
    }

    /// The rates of the sweep in the order they are run: log-spaced from rate_max down to
    /// rate_min (both included), then back up for down-up.
    pub fn schedule(&self) -> Vec<(Branch, f64)> {
        let decades = (self.rate_max / self.rate_min).log10();
        let steps = (decades * self.rates_per_decade as f64 - 1e-9).ceil().max(0.0) as usize;
        let down: Vec<f64> = (0..=steps)
            .map(|k| {
                if k == steps {
                    self.rate_min
                } else {
                    self.rate_max * 10f64.powf(-(k as f64) / self.rates_per_decade as f64)
                }
            })
            .collect();
        let mut out: Vec<(Branch, f64)> = down.iter().map(|&r| (Branch::Down, r)).collect();
        if self.sweep == Sweep::DownUp {
            out.extend(down.iter().rev().skip(1).map(|&r| (Branch::Up, r)));
        }
        out
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Branch {
    Down,
    Up,
}

impl Branch {
    pub fn name(self) -> &'static str {
        match self {
            Branch::Down => "down",
            Branch::Up => "up",
        }
    }
}

/// " (line L, key TABLE.KEY)" for a toml error span: the line it starts on, and the key of that
/// line with the table it sits in, where the line holds one `key = value`.
fn span_hint(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(r) = span else { return String::new() };
    let at = r.start.min(text.len());
    let line_start = text[..at].rfind('\n').map_or(0, |k| k + 1);
    let line_no = text[..line_start].matches('\n').count() + 1;
    let line = text[line_start..].lines().next().unwrap_or("");
    let key = match line.split_once('=') {
        Some((k, v)) if !v.contains('=') && !k.trim().is_empty() && !k.trim_start().starts_with('[') => Some(k.trim()),
        _ => None,
    };
    let table = text[..line_start].lines().rev().map(str::trim).find(|l| l.starts_with('[')).map(|l| l.trim_matches(|c| c == '[' || c == ']').trim());
    match (table, key) {
        (Some(t), Some(k)) => format!(" (line {line_no}, key {t}.{k})"),
        (None, Some(k)) => format!(" (line {line_no}, key {k})"),
        _ => format!(" (line {line_no})"),
    }
}

#[cfg(test)]
mod tests {
    use super::{span_hint, RunConfig};

    #[test]
    fn a_parse_error_names_its_line_and_key() {
        let text = "version = 1\nkind = \"strain\"\nseed = 1\n[system]\nn = 64\nphi = [0.8]\nbogus = 3\n";
        let err = RunConfig::from_toml(text, "test").unwrap_err().to_string();
        // the span starts at the line's first character: still that line, not the one before
        assert!(err.contains("unknown field `bogus`") && err.contains("(line 7, key system.bogus)"), "{err}");
        let at = |s: &str| text.find(s).map(|k| k..k + s.len());
        assert_eq!(span_hint(text, at("64")), " (line 5, key system.n)");
        assert_eq!(span_hint(text, at("1\nkind")), " (line 1, key version)");
        // a table header or an inline table has no one key to name
        assert_eq!(span_hint(text, at("[system]")), " (line 4)");
        assert_eq!(span_hint("a = { b = 1, c = 2 }\n", Some(9..10)), " (line 1)");
        assert_eq!(span_hint(text, None), "");
    }
}
