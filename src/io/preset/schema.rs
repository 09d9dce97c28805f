//! Tissue presets: the TOML files `keyhole fit` writes and the real-time
//! engine and simulator load.
//!
//! This module owns the preset schema, its validation (ranges that a
//! physically meaningful capsule can have) and safe writing (never
//! overwriting a user's file unless asked).
//!
//! ```toml
//! format = "keyhole-preset"
//! version = 1
//! name = "cap1"
//! created = "2026-12-14T21:35:05Z"
//!
//! [capsule]
//! law = "fung-demiray"
//! mu_N_per_mm = 0.174839
//! gamma = 2.68764
//! offset_N = -0.137631
//! damage_tension_N_per_mm = 0.5  # optional: derived from the law otherwise
//!
//! [capsule.stderr]        # optional: from the fit
//! mu_N_per_mm = 0.0012
//! gamma = 0.02
//! offset_N = 0.004
//!
//! [interior]              # optional: 3-D Demiray interior (defaults otherwise)
//! mu_N_per_mm2 = 0.002
//! gamma = 2.0
//! bulk_N_per_mm2 = 0.2
//!
//! [source]                # optional: provenance
//! recording = "cap1.csv"
//! ```

use crate::mechanics::material::{Law, LawKind, MaterialError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The atomic writer, under the path the binary and the window know it by.
pub use crate::io::atomic::{write_new_file, WriteError};

pub const FORMAT: &str = "keyhole-preset";
pub const VERSION: u32 = 1;

/// Ranges a preset is checked against on load (μ in N/mm).
pub const MU_RANGE: (f64, f64) = (1e-6, 100.0);
pub const GAMMA_RANGE: (f64, f64) = (0.0, 50.0);
pub const BETA_RANGE: (f64, f64) = (0.0, 10.0);
pub const OFFSET_RANGE_N: (f64, f64) = (-100.0, 100.0);
/// CapsuleParams damage tension (N/mm): the derived values of the bundled presets
/// are 0.06–0.87 N/mm; the range leaves room either side.
pub const DAMAGE_TENSION_RANGE: (f64, f64) = (1e-4, 10.0);
/// Interior shear modulus (N/mm² = MPa): 10 Pa to 1 MPa covers soft tissue.
pub const INTERIOR_MU_RANGE: (f64, f64) = (1e-5, 1.0);
/// Interior bulk modulus over shear modulus: from compressible (ν ≈ 0.3) to
/// nearly incompressible (ν ≈ 0.49995).
pub const INTERIOR_BULK_RATIO_RANGE: (f64, f64) = (2.0, 1e4);

#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    // The OS error is part of the message, not a `source` too (a chain
    // printer would repeat it).
    #[error("{path}: cannot read: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: cannot write: {error}")]
    Write { path: PathBuf, error: std::io::Error },
    #[error("{path}: not a valid preset: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: `format` is `{found}`, expected `{FORMAT}`")]
    WrongFormat { path: PathBuf, found: String },
    #[error("{path}: preset version {found} is not supported (this keyhole reads version {VERSION})")]
    UnsupportedVersion { path: PathBuf, found: u32 },
    #[error("{path}: {field} = {value} is out of range [{lo}, {hi}]")]
    OutOfRange { path: PathBuf, field: &'static str, value: f64, lo: f64, hi: f64 },
    #[error("{path}: the {law} law needs capsule.{field}")]
    MissingParameter { path: PathBuf, law: LawKind, field: &'static str },
    #[error("{path}: {source}")]
    Material { path: PathBuf, source: MaterialError },
    #[error("{path} exists; pass --force to overwrite it")]
    WouldOverwrite { path: PathBuf },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    pub format: String,
    pub version: u32,
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub created: Option<String>,
    pub capsule: CapsuleParams,
    /// Interior tissue (3-D Demiray law); absent means the documented
    /// defaults of [`crate::engine::interior::Demiray3d::spleen_default`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interior: Option<InteriorParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<Source>,
    /// `[viscoelastic]`: quasi-linear viscoelastic relaxation found by
    /// `keyhole diagnose` (optional; absent means purely elastic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscoelastic: Option<Viscoelastic>,
    /// `[preconditioning]`: cycle-dependent softening (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preconditioning: Option<Preconditioning>,
    /// `[extension]`: another diagnosed effect and its parameters (optional,
    /// informational: the effect of the rig or of the clamping).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extension: Option<Extension>,
}

/// `[viscoelastic]`: normalised Prony series of quasi-linear viscoelasticity,
/// `G(t) = 1 − Σ g_i (1 − e^{−t/τ_i})` (Fung, *Biomechanics*, §7.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Viscoelastic {
    pub g: Vec<f64>,
    pub tau_s: Vec<f64>,
}

/// `[preconditioning]`: modulus of cycle `c` is `μ[1 − s(1 − e^{−(c−1)/c0})]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preconditioning {
    pub softening: f64,
    pub cycles_scale: f64,
}

impl Preconditioning {
    /// Factor on the capsule modulus in loading cycle `cycle` (1-based):
    /// `1 − s(1 − e^{−(c−1)/c0})`, the analysis' preconditioning model
    /// (`crate::identify::diagnose::hypotheses`, `preconditioning`). Cycle 1 is 1.
    pub fn modulus_factor(&self, cycle: usize) -> f64 {
        let c = cycle.max(1) as f64;
        1.0 + self.softening * (-(c - 1.0) / self.cycles_scale).exp_m1()
    }
}

/// `[extension]`: a diagnosed effect by catalogue id, with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extension {
    pub effect: String,
    pub params: std::collections::BTreeMap<String, f64>,
}

/// `[interior]`: the 3-D Demiray law `W = μ/(2γ)(exp(γ(Ī1 − 3)) − 1) + κ/2 (ln J)²`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteriorParams {
    #[serde(rename = "mu_N_per_mm2")]
    pub mu: f64,
    pub gamma: f64,
    #[serde(rename = "bulk_N_per_mm2")]
    pub bulk: f64,
}

/// `[capsule]`: the capsule's membrane law and its fitted parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleParams {
    /// The membrane law the parameters belong to.
    pub law: LawKind,
    /// Modulus μ (N/mm): the shear modulus times the capsule's thickness.
    #[serde(rename = "mu_N_per_mm")]
    pub mu: f64,
    /// Stiffening exponent γ of Fung–Demiray (dimensionless; absent for
    /// the other laws).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Ratio β = C2/C1 of Mooney–Rivlin (absent for the other laws).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// Force offset ε of the recording the law was fitted to (N; absent: 0).
    #[serde(rename = "offset_N", default)]
    pub offset: f64,
    /// Tension (N per mm of reference length) above which the capsule
    /// counts as over-stressed: the simulator's tension colours and
    /// over-stress metric are relative to it. Absent: derived from the
    /// preset's law ([`crate::io::preset::bundled::damage_tension`]).
    #[serde(rename = "damage_tension_N_per_mm", default, skip_serializing_if = "Option::is_none")]
    pub damage_tension: Option<f64>,
    /// `[capsule.stderr]`: the fit's standard errors (absent for a preset
    /// written by hand or a fit that left a parameter undetermined).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stderr: Option<Uncertainty>,
}

/// `[capsule.stderr]`: one standard error of each fitted capsule parameter,
/// in its units (`keyhole fit` writes it when the data determine every
/// parameter; otherwise it is absent and the report says which is not).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uncertainty {
    /// One standard error of `mu_N_per_mm` (N/mm).
    #[serde(rename = "mu_N_per_mm")]
    pub mu: f64,
    /// Of `offset_N` (N).
    #[serde(rename = "offset_N")]
    pub offset: f64,
    /// Of `gamma`, where the law has it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Of `beta`, where the law has it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    pub recording: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_points: Option<usize>,
    #[serde(rename = "rms_N", default, skip_serializing_if = "Option::is_none")]
    pub rms: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_radius_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamp_radius_mm: Option<f64>,
}

impl Preset {
    /// A preset for law parameters in [`LawKind::param_names`] order.
    pub fn new(name: &str, law: LawKind, params: &[f64], offset: f64) -> Preset {
        let shape = params.get(1).copied();
        Preset {
            format: FORMAT.into(),
            version: VERSION,
            name: name.into(),
            created: Some(humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()),
            capsule: CapsuleParams {
                law,
                mu: params[0],
                gamma: if law == LawKind::FungDemiray { shape } else { None },
                beta: if law == LawKind::MooneyRivlin { shape } else { None },
                offset,
                damage_tension: None,
                stderr: None,
            },
            interior: None,
            source: None,
            viscoelastic: None,
            preconditioning: None,
            extension: None,
        }
    }

    /// The interior law: the preset's `[interior]`, else the defaults.
    pub fn interior(&self) -> Result<crate::engine::interior::Demiray3d, MaterialError> {
        match self.interior {
            Some(i) => crate::engine::interior::Demiray3d::new(i.mu, i.gamma, i.bulk),
            None => Ok(crate::engine::interior::Demiray3d::spleen_default()),
        }
    }

    /// The capsule law this preset describes.
    pub fn law(&self) -> Result<Law, MaterialError> {
        self.capsule.law.build(&self.law_params_unchecked())
    }

    /// The capsule law in loading cycle `cycle` (1-based): the modulus
    /// softened by `[preconditioning]` when present (all three laws are
    /// linear in their modulus, so this scales the capsule's stiffness).
    pub fn law_for_cycle(&self, cycle: usize) -> Result<Law, MaterialError> {
        let mut params = self.law_params_unchecked();
        if let Some(p) = self.preconditioning {
            params[0] *= p.modulus_factor(cycle);
        }
        self.capsule.law.build(&params)
    }

    fn law_params_unchecked(&self) -> Vec<f64> {
        let c = &self.capsule;
        match c.law {
            LawKind::FungDemiray => vec![c.mu, c.gamma.unwrap_or(f64::NAN)],
            LawKind::MooneyRivlin => vec![c.mu, c.beta.unwrap_or(f64::NAN)],
            LawKind::NeoHookean => vec![c.mu],
        }
    }

    /// Reads a preset from TOML text (`path` names it in errors). A key or
    /// table the schema does not know is an error naming it, its line and
    /// the nearest valid key, never silently dropped.
    pub fn parse(text: &str, path: &Path) -> Result<Preset, PresetError> {
        let p: Preset = toml::from_str(text)
            .map_err(|e| PresetError::Parse { path: path.into(), message: with_suggestion(e.to_string()) })?;
        p.validate(path)?;
        Ok(p)
    }

    pub fn load(path: &Path) -> Result<Preset, PresetError> {
        let text = std::fs::read_to_string(path).map_err(|error| PresetError::Io { path: path.into(), error })?;
        Preset::parse(&text, path)
    }

    /// Checks format, version, required parameters and ranges.
    pub fn validate(&self, path: &Path) -> Result<(), PresetError> {
        let path_buf = || path.to_path_buf();
        if self.format != FORMAT {
            return Err(PresetError::WrongFormat { path: path_buf(), found: self.format.clone() });
        }
        if self.version != VERSION {
            return Err(PresetError::UnsupportedVersion { path: path_buf(), found: self.version });
        }
        let c = &self.capsule;
        let range = |field: &'static str, value: f64, (lo, hi): (f64, f64)| {
            if value.is_finite() && value >= lo && value <= hi {
                Ok(())
            } else {
                Err(PresetError::OutOfRange { path: path_buf(), field, value, lo, hi })
            }
        };
        range("capsule.mu_N_per_mm", c.mu, MU_RANGE)?;
        range("capsule.offset_N", c.offset, OFFSET_RANGE_N)?;
        if let Some(t) = c.damage_tension {
            range("capsule.damage_tension_N_per_mm", t, DAMAGE_TENSION_RANGE)?;
        }
        match c.law {
            LawKind::FungDemiray => {
                let g =
                    c.gamma.ok_or(PresetError::MissingParameter { path: path_buf(), law: c.law, field: "gamma" })?;
                range("capsule.gamma", g, GAMMA_RANGE)?;
            }
            LawKind::MooneyRivlin => {
                let b = c.beta.ok_or(PresetError::MissingParameter { path: path_buf(), law: c.law, field: "beta" })?;
                range("capsule.beta", b, BETA_RANGE)?;
            }
            LawKind::NeoHookean => {}
        }
        self.law().map_err(|source| PresetError::Material { path: path_buf(), source })?;
        if let Some(i) = self.interior {
            range("interior.mu_N_per_mm2", i.mu, INTERIOR_MU_RANGE)?;
            range("interior.gamma", i.gamma, GAMMA_RANGE)?;
            let ratio = i.bulk / i.mu;
            if !(ratio >= INTERIOR_BULK_RATIO_RANGE.0 && ratio <= INTERIOR_BULK_RATIO_RANGE.1) {
                return Err(PresetError::OutOfRange {
                    path: path_buf(),
                    field: "interior.bulk_N_per_mm2 / mu_N_per_mm2",
                    value: ratio,
                    lo: INTERIOR_BULK_RATIO_RANGE.0,
                    hi: INTERIOR_BULK_RATIO_RANGE.1,
                });
            }
            self.interior().map_err(|source| PresetError::Material { path: path_buf(), source })?;
        }
        if let Some(v) = &self.viscoelastic {
            if v.g.len() != v.tau_s.len() || v.g.is_empty() {
                return Err(PresetError::Parse {
                    path: path_buf(),
                    message: "viscoelastic.g and viscoelastic.tau_s must be non-empty lists of one length".into(),
                });
            }
            for (&g, &tau) in v.g.iter().zip(&v.tau_s) {
                range("viscoelastic.g", g, (0.0, 0.999))?;
                range("viscoelastic.tau_s", tau, (1e-4, 1e7))?;
            }
            range("viscoelastic.g (sum)", v.g.iter().sum::<f64>(), (0.0, 0.999))?;
        }
        if let Some(p) = self.preconditioning {
            range("preconditioning.softening", p.softening, (0.0, 0.999))?;
            range("preconditioning.cycles_scale", p.cycles_scale, (1e-3, 1e3))?;
        }
        if let Some(e) = &self.extension {
            for (k, v) in &e.params {
                if !v.is_finite() {
                    return Err(PresetError::Parse {
                        path: path_buf(),
                        message: format!("extension.params.{k} is not finite"),
                    });
                }
            }
        }
        Ok(())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("preset serialises")
    }

    /// Writes the preset; refuses to replace an existing file unless `overwrite`.
    pub fn save(&self, path: &Path, overwrite: bool) -> Result<(), PresetError> {
        write_new_file(path, self.to_toml().as_bytes(), overwrite).map_err(|e| match e {
            WriteError::Exists => PresetError::WouldOverwrite { path: path.into() },
            WriteError::Io(error) => PresetError::Write { path: path.into(), error },
        })
    }
}

/// A TOML error about an unknown key (`unknown field `gama`, expected one
/// of `law`, `mu_N_per_mm`, …`) gets the nearest valid key appended.
fn with_suggestion(message: String) -> String {
    let Some(rest) = message.split("unknown field `").nth(1) else { return message };
    let Some((unknown, expected)) = rest.split_once('`') else { return message };
    let candidates: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let nearest = candidates.iter().min_by_key(|c| edit_distance(&unknown.to_lowercase(), &c.to_lowercase()));
    match nearest {
        Some(c) if edit_distance(&unknown.to_lowercase(), &c.to_lowercase()) <= unknown.len().max(3) / 2 + 1 => {
            format!("{}\nunknown key `{unknown}`: did you mean `{c}`?", message.trim_end())
        }
        _ => format!(
            "{}\nunknown key `{unknown}` (the schema is in docs and `keyhole fit --preset-out`)",
            message.trim_end()
        ),
    }
}

/// Levenshtein distance of two strings, by characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (prev + usize::from(ca != cb)).min(row[j] + 1).min(row[j + 1] + 1);
            prev = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_validation() {
        let mut p = Preset::new("cap1", LawKind::FungDemiray, &[0.174839, 2.68764], -0.137631);
        p.capsule.stderr = Some(Uncertainty { mu: 0.001, gamma: Some(0.01), beta: None, offset: 0.002 });
        let text = p.to_toml();
        let q = Preset::parse(&text, Path::new("x.toml")).unwrap();
        assert_eq!(p, q);
        assert!(text.contains("mu_N_per_mm = 0.174839"), "{text}");
        assert_eq!(q.law().unwrap().params(), vec![0.174839, 2.68764]);

        let bad = text.replace("gamma = 2.68764", "gamma = 99.0");
        let e = Preset::parse(&bad, Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("capsule.gamma = 99 is out of range"), "{e}");
        let bad = text.replace("mu_N_per_mm = 0.174839", "mu_N_per_mm = -1.0");
        assert!(matches!(
            Preset::parse(&bad, Path::new("x.toml")),
            Err(PresetError::OutOfRange { field: "capsule.mu_N_per_mm", .. })
        ));
        let bad = text.replace("gamma = 2.68764\n", "");
        assert!(matches!(Preset::parse(&bad, Path::new("x.toml")), Err(PresetError::MissingParameter { .. })));
        let bad = text.replace("keyhole-preset", "other");
        assert!(matches!(Preset::parse(&bad, Path::new("x.toml")), Err(PresetError::WrongFormat { .. })));
        assert!(matches!(Preset::parse("not toml [", Path::new("x.toml")), Err(PresetError::Parse { .. })));
        // Interior parameters: defaults when absent, validated when present.
        assert_eq!(q.interior().unwrap(), crate::engine::interior::Demiray3d::spleen_default());
        let with = format!("{text}\n[interior]\nmu_N_per_mm2 = 0.003\ngamma = 1.5\nbulk_N_per_mm2 = 0.3\n");
        let p2 = Preset::parse(&with, Path::new("x.toml")).unwrap();
        assert_eq!(p2.interior().unwrap().mu(), 0.003);
        let soft = with.replace("bulk_N_per_mm2 = 0.3", "bulk_N_per_mm2 = 0.003");
        let e = Preset::parse(&soft, Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("interior.bulk_N_per_mm2"), "{e}");
        // The damage tension: absent unless named, kept, validated.
        assert_eq!(q.capsule.damage_tension, None);
        assert!(!text.contains("damage_tension"), "{text}");
        let mut named = q.clone();
        named.capsule.damage_tension = Some(0.35);
        let text = named.to_toml();
        assert!(text.contains("damage_tension_N_per_mm = 0.35"), "{text}");
        assert_eq!(Preset::parse(&text, Path::new("x.toml")).unwrap(), named);
        let bad = text.replace("damage_tension_N_per_mm = 0.35", "damage_tension_N_per_mm = 0.0");
        let e = Preset::parse(&bad, Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("capsule.damage_tension_N_per_mm = 0 is out of range"), "{e}");
    }

    #[test]
    fn preconditioning_softens_later_cycles() {
        let mut p = Preset::new("cap1", LawKind::FungDemiray, &[0.2, 2.5], 0.0);
        assert_eq!(p.law_for_cycle(3).unwrap().params(), vec![0.2, 2.5]);
        p.preconditioning = Some(Preconditioning { softening: 0.3, cycles_scale: 1.5 });
        let p = Preset::parse(&p.to_toml(), Path::new("x.toml")).unwrap();
        let pc = p.preconditioning.unwrap();
        assert_eq!(pc.modulus_factor(1), 1.0);
        assert_eq!(p.law_for_cycle(1).unwrap().params(), vec![0.2, 2.5]);
        for c in 2..6 {
            let want = 1.0 - 0.3 * (1.0 - (-((c - 1) as f64) / 1.5).exp());
            assert!((pc.modulus_factor(c) - want).abs() < 1e-15);
            let mu = p.law_for_cycle(c).unwrap().params()[0];
            assert!((mu - 0.2 * want).abs() < 1e-15 && mu < p.law_for_cycle(c - 1).unwrap().params()[0]);
        }
        assert!((pc.modulus_factor(1000) - 0.7).abs() < 1e-12);
    }

    #[test]
    fn misspelt_keys_and_tables_are_errors_naming_the_nearest_key() {
        let text = Preset::new("cap1", LawKind::FungDemiray, &[0.174839, 2.68764], -0.137631).to_toml();
        let table = format!("{text}\n[viscoelastc]\ng = [0.2]\ntau_s = [1.0]\n");
        let e = Preset::parse(&table, Path::new("p.toml")).unwrap_err().to_string();
        assert!(e.contains("p.toml") && e.contains("viscoelastc") && e.contains("line"), "{e}");
        assert!(e.contains("did you mean `viscoelastic`?"), "{e}");
        let key = text.replace("gamma = 2.68764", "gama = 40.0\ngamma = 2.68764");
        let e = Preset::parse(&key, Path::new("p.toml")).unwrap_err().to_string();
        assert!(e.contains("did you mean `gamma`?") && e.contains("line"), "{e}");
        let key = text.replace("[capsule]", "[capsule]\nmu_n_per_mm = 99");
        let e = Preset::parse(&key, Path::new("p.toml")).unwrap_err().to_string();
        assert!(e.contains("did you mean `mu_N_per_mm`?"), "{e}");
        assert_eq!(edit_distance("gama", "gamma"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
    }

    #[test]
    fn never_overwrites_without_asking() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.toml");
        std::fs::write(&path, "user's own file").unwrap();
        let p = Preset::new("x", LawKind::NeoHookean, &[0.05], 0.0);
        assert!(matches!(p.save(&path, false), Err(PresetError::WouldOverwrite { .. })));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "user's own file");
        p.save(&path, true).unwrap();
        assert!(Preset::load(&path).is_ok());
    }
}
