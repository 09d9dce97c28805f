//! The simulator's tissue presets: the bundled ones, live edits, saving, and
//! what the clinician's preset panel shows next to them.
//!
//! This module owns the *catalogue* (the seed's three fitted capsule samples
//! cap1–cap3 and a default, embedded from `assets/presets/*.toml`), validated
//! single-parameter edits of a [`Preset`] (μ, γ/β and the interior law),
//! "save as a new preset" without overwriting, the preset's indentation force
//! curve on the seed's rig, the source recording it was fitted to, and the
//! capsule's damage tension that the tension colouring and the over-stress
//! metric are relative to. The file schema and its validation stay in
//! [`crate::io::preset`].
//!
//! Bundled values are seed 000 (Davies, Carter et al.), Section 4.3, the
//! M = 20 rows: cap1 μ = 0.174839 N/mm, γ = 2.68764, ε = −0.137631 N;
//! cap2 μ = 0.041384, γ = 0.91093, ε = −0.128896; cap3 μ = 0.019192,
//! γ = 1.05071, ε = −0.051323 — the same values the independent reference
//! curves in `shared/data/reference-indentation` were computed for (checked by
//! the unit tests against those files).

use crate::engine::interior::Demiray3d;
use crate::identify::fit::FitError;
use crate::io::preset::{InteriorParams, Preset, PresetError};
use crate::io::recording::{Recording, RecordingError};
use crate::mechanics::material::{LawKind, MembraneLaw};
use crate::mechanics::membrane::{Geometry, IndentationSolver, SolveError, SolverOptions};
use std::path::{Path, PathBuf};

/// The bundled presets, by name, as TOML text (embedded at build time).
pub const BUNDLED: [(&str, &str); 4] = [
    ("default", include_str!("../../../assets/presets/default.toml")),
    ("cap1", include_str!("../../../assets/presets/cap1.toml")),
    ("cap2", include_str!("../../../assets/presets/cap2.toml")),
    ("cap3", include_str!("../../../assets/presets/cap3.toml")),
];

/// Depth (mm) of the deepest indentation of the seed's experiments: the
/// samples were loaded to about 16 mm (seed 000, Figure 4.1; the reference
/// curves run to the same depth) and bore it without tearing.
pub const SEED_MAX_DEPTH_MM: f64 = 16.0;

#[derive(Debug, thiserror::Error)]
pub enum PresetsError {
    #[error("no bundled preset named `{name}` (bundled: {known})")]
    UnknownBundled { name: String, known: String },
    #[error(transparent)]
    Preset(#[from] PresetError),
    #[error("{parameter} = {value}: {why}")]
    InvalidEdit { parameter: &'static str, value: f64, why: String },
    #[error("preset name must be non-empty and one line, got `{0}`")]
    BadName(String),
    #[error("indentation curve of preset `{name}`: {source}")]
    Curve { name: String, source: FitError },
    #[error("damage tension of preset `{name}`: {source}")]
    Damage { name: String, source: SolveError },
    #[error("preset `{name}` names source recording `{recording}`, but it is at none of: {tried}")]
    SourceNotFound { name: String, recording: String, tried: String },
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

/// Names of the bundled presets, default first.
pub fn bundled_names() -> Vec<&'static str> {
    BUNDLED.iter().map(|(n, _)| *n).collect()
}

/// A bundled preset by name, parsed and validated.
pub fn bundled(name: &str) -> Result<Preset, PresetsError> {
    let (_, text) = BUNDLED
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| PresetsError::UnknownBundled { name: name.into(), known: bundled_names().join(", ") })?;
    Ok(Preset::parse(text, Path::new(&format!("<bundled preset {name}>")))?)
}

/// The simulator's default tissue (cap2's capsule, the interior defaults).
pub fn default_preset() -> Preset {
    bundled("default").expect("the bundled default preset is valid (unit-tested)")
}

/// A preset TOML written by `keyhole fit` (or saved from the panel).
pub fn load(path: &Path) -> Result<Preset, PresetsError> {
    Ok(Preset::load(path)?)
}

/// One editable tissue parameter of the preset panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Parameter {
    /// CapsuleParams modulus μ (N/mm).
    CapsuleMu,
    /// The capsule law's shape parameter: γ (Fung–Demiray) or β
    /// (Mooney–Rivlin); the neo-Hookean law has none.
    CapsuleShape,
    /// Interior shear modulus μ (N/mm²).
    InteriorMu,
    /// Interior exponent γ.
    InteriorGamma,
    /// Interior bulk modulus κ (N/mm²).
    InteriorBulk,
}

impl Parameter {
    pub const ALL: [Parameter; 5] = [
        Parameter::CapsuleMu,
        Parameter::CapsuleShape,
        Parameter::InteriorMu,
        Parameter::InteriorGamma,
        Parameter::InteriorBulk,
    ];

    /// The preset file's key for this parameter (shape: as the law names it).
    pub fn key(self, law: LawKind) -> &'static str {
        match self {
            Parameter::CapsuleMu => "capsule.mu_N_per_mm",
            Parameter::CapsuleShape => match law {
                LawKind::MooneyRivlin => "capsule.beta",
                _ => "capsule.gamma",
            },
            Parameter::InteriorMu => "interior.mu_N_per_mm2",
            Parameter::InteriorGamma => "interior.gamma",
            Parameter::InteriorBulk => "interior.bulk_N_per_mm2",
        }
    }

    /// Whether a preset with capsule law `law` has this parameter.
    pub fn applies_to(self, law: LawKind) -> bool {
        self != Parameter::CapsuleShape || law != LawKind::NeoHookean
    }

    /// The range the preset validation accepts (the interior bulk modulus is
    /// further limited relative to the interior μ, see
    /// [`crate::io::preset::INTERIOR_BULK_RATIO_RANGE`]).
    pub fn range(self, law: LawKind) -> (f64, f64) {
        use crate::io::preset::*;
        match self {
            Parameter::CapsuleMu => MU_RANGE,
            Parameter::CapsuleShape if law == LawKind::MooneyRivlin => BETA_RANGE,
            Parameter::CapsuleShape | Parameter::InteriorGamma => GAMMA_RANGE,
            Parameter::InteriorMu => INTERIOR_MU_RANGE,
            Parameter::InteriorBulk => {
                (INTERIOR_MU_RANGE.0 * INTERIOR_BULK_RATIO_RANGE.0, INTERIOR_MU_RANGE.1 * INTERIOR_BULK_RATIO_RANGE.1)
            }
        }
    }

    /// Whether a change of this parameter changes the interior force field
    /// (the engine rebuilds it) rather than only the capsule law.
    pub fn is_interior(self) -> bool {
        matches!(self, Parameter::InteriorMu | Parameter::InteriorGamma | Parameter::InteriorBulk)
    }
}

/// The interior parameters of `preset`, its defaults written out if absent.
pub fn interior_params(preset: &Preset) -> InteriorParams {
    preset.interior.unwrap_or_else(|| {
        let d = Demiray3d::spleen_default();
        InteriorParams { mu: d.mu(), gamma: d.gamma(), bulk: d.bulk() }
    })
}

/// The current value of `parameter` (None: the law has no such parameter).
pub fn value(preset: &Preset, parameter: Parameter) -> Option<f64> {
    let c = &preset.capsule;
    let i = interior_params(preset);
    match parameter {
        Parameter::CapsuleMu => Some(c.mu),
        Parameter::CapsuleShape => match c.law {
            LawKind::FungDemiray => c.gamma,
            LawKind::MooneyRivlin => c.beta,
            LawKind::NeoHookean => None,
        },
        Parameter::InteriorMu => Some(i.mu),
        Parameter::InteriorGamma => Some(i.gamma),
        Parameter::InteriorBulk => Some(i.bulk),
    }
}

/// `preset` with one parameter changed, validated as a whole preset (the
/// same ranges as loading a file). The input is left as it was on error.
pub fn with_parameter(preset: &Preset, parameter: Parameter, value: f64) -> Result<Preset, PresetsError> {
    let law = preset.capsule.law;
    let invalid = |why: String| PresetsError::InvalidEdit { parameter: parameter.key(law), value, why };
    if !parameter.applies_to(law) {
        return Err(invalid(format!("the {law} law has no shape parameter")));
    }
    let mut p = preset.clone();
    let mut interior = interior_params(preset);
    match parameter {
        Parameter::CapsuleMu => p.capsule.mu = value,
        Parameter::CapsuleShape if law == LawKind::MooneyRivlin => p.capsule.beta = Some(value),
        Parameter::CapsuleShape => p.capsule.gamma = Some(value),
        Parameter::InteriorMu => interior.mu = value,
        Parameter::InteriorGamma => interior.gamma = value,
        Parameter::InteriorBulk => interior.bulk = value,
    }
    if parameter.is_interior() {
        p.interior = Some(interior);
    }
    p.validate(Path::new("<live edit>")).map_err(|e| match e {
        PresetError::OutOfRange { field, value, lo, hi, .. } => {
            PresetsError::InvalidEdit { parameter: field, value, why: format!("out of range [{lo}, {hi}]") }
        }
        other => invalid(other.to_string()),
    })?;
    Ok(p)
}

/// Saves `preset` under a new `name` at `path`; an existing file is replaced
/// only with `overwrite` (the panel's explicit confirmation). The creation
/// time is set to now; the source and uncertainties are kept, since an
/// edited preset still descends from them.
pub fn save_as(preset: &Preset, name: &str, path: &Path, overwrite: bool) -> Result<Preset, PresetsError> {
    let name = name.trim();
    if name.is_empty() || name.contains('\n') {
        return Err(PresetsError::BadName(name.into()));
    }
    let mut p = preset.clone();
    p.name = name.into();
    p.created = Some(humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string());
    p.validate(path)?;
    p.save(path, overwrite)?;
    Ok(p)
}

/// The probe rig a preset's curve is computed on: the radii its source
/// recording names, else the seed's rig (a = 2.25 mm, A = 22.35 mm).
pub fn rig(preset: &Preset) -> Geometry {
    let s = preset.source.as_ref();
    let g = Geometry {
        probe_radius: s.and_then(|s| s.probe_radius_mm).unwrap_or(Geometry::SEED_RIG.probe_radius),
        clamp_radius: s.and_then(|s| s.clamp_radius_mm).unwrap_or(Geometry::SEED_RIG.clamp_radius),
    };
    if g.validate().is_ok() {
        g
    } else {
        Geometry::SEED_RIG
    }
}

/// A force–depth curve for display.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub depth_mm: Vec<f64>,
    pub force_n: Vec<f64>,
}

/// The preset's indentation force curve `2π|Λ| + ε` (seed 000 eq. (4.12)
/// plus the fitted offset ε, so it lies on the data it was fitted to) on its
/// rig ([`rig`]), at `n` equally spaced depths from `max_depth / n` to
/// `max_depth` mm.
pub fn indentation_curve(preset: &Preset, max_depth: f64, n: usize) -> Result<Curve, PresetsError> {
    let name = preset.name.clone();
    if !(max_depth > 0.0 && max_depth.is_finite()) || n == 0 {
        return Err(PresetsError::Curve {
            name,
            source: FitError::Solve(SolveError::InvalidDepth { depth: max_depth }),
        });
    }
    let depths: Vec<f64> = (1..=n).map(|k| max_depth * k as f64 / n as f64).collect();
    let law = preset.law().map_err(|e| PresetsError::Curve { name: name.clone(), source: e.into() })?;
    let force = crate::identify::fit::indentation_curve(
        law.kind(),
        &law.params(),
        preset.capsule.offset,
        rig(preset),
        &depths,
        SolverOptions::default(),
    )
    .map_err(|source| PresetsError::Curve { name, source })?;
    Ok(Curve { depth_mm: depths, force_n: force })
}

/// Where a preset's source recording may be: as written if absolute, else
/// next to the preset file (when it came from one), then relative to the
/// working directory (`keyhole fit` writes the path as given to it).
pub fn source_candidates(preset: &Preset, preset_file: Option<&Path>) -> Vec<PathBuf> {
    let Some(src) = &preset.source else { return vec![] };
    let rec = PathBuf::from(&src.recording);
    if rec.is_absolute() {
        return vec![rec];
    }
    let mut out = vec![];
    if let Some(dir) = preset_file.and_then(Path::parent) {
        out.push(dir.join(&rec));
    }
    out.push(rec);
    out
}

/// The recording the preset was fitted to, for the side-by-side display:
/// `None` if the preset names none (the bundled ones), an error naming every
/// place looked at if it names one that cannot be found.
pub fn source_recording(preset: &Preset, preset_file: Option<&Path>) -> Result<Option<Recording>, PresetsError> {
    let Some(src) = &preset.source else { return Ok(None) };
    let candidates = source_candidates(preset, preset_file);
    match candidates.iter().find(|p| p.is_file()) {
        Some(p) => Ok(Some(Recording::read(p)?)),
        None => Err(PresetsError::SourceNotFound {
            name: preset.name.clone(),
            recording: src.recording.clone(),
            tried: candidates.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        }),
    }
}

/// The capsule's damage tension (N per mm of reference length) for
/// `preset`: its `capsule.damage_tension_N_per_mm` when it names one (a
/// clinician's value, e.g. from a tensile test), else
/// [`derived_damage_tension`].
pub fn damage_tension(preset: &Preset) -> Result<f64, PresetsError> {
    match preset.capsule.damage_tension {
        Some(t) => Ok(t),
        None => derived_damage_tension(preset),
    }
}

/// The damage tension derived from the preset's law: the largest principal
/// tension `max(t1, t2)` (seed 000
/// eqs. (4.7)–(4.8)) in the seed's indentation test at its deepest depth,
/// [`SEED_MAX_DEPTH_MM`] on the seed's rig, found with the shooting solver.
/// The largest tension is at the probe edge, where `λ2 = r/R = 1` and `λ1`
/// is the solution's `λ1*` (so no profile needs integrating; the unit test
/// checks this against the integrated profile).
///
/// Why this number: the seeds give no failure tension of spleen capsule
/// (seed 000 only says it tears when clamped and pulled), but they show
/// every sample *bearing* this load. So a tension ratio above 1 means
/// "beyond anything this tissue was shown to survive" — a conservative,
/// material-specific threshold, not a measured strength. It scales with the
/// preset's stiffness and nonlinearity, so the colour scale means the same
/// for stiff and soft presets.
pub fn derived_damage_tension(preset: &Preset) -> Result<f64, PresetsError> {
    let name = preset.name.clone();
    let damage = |source| PresetsError::Damage { name: name.clone(), source };
    let law = preset.law().map_err(|e| damage(SolveError::Material { depth: 0.0, source: e }))?;
    let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-8)).map_err(damage)?;
    let sol = solver.solve(SEED_MAX_DEPTH_MM).map_err(damage)?;
    let t = law
        .tensions(sol.lambda1_probe, 1.0)
        .map_err(|e| damage(SolveError::Material { depth: SEED_MAX_DEPTH_MM, source: e }))?;
    Ok(t.t1.max(t.t2))
}

#[cfg(test)]
mod tests {
    use super::*;

    const REFERENCE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/reference-indentation");

    #[test]
    fn bundled_presets_are_the_seed_fits_of_the_reference_data() {
        assert_eq!(bundled_names(), vec!["default", "cap1", "cap2", "cap3"]);
        for name in ["cap1", "cap2", "cap3"] {
            let p = bundled(name).unwrap();
            assert_eq!(p.name, name);
            assert_eq!(p.capsule.law, LawKind::FungDemiray);
            let rec = Recording::read(&Path::new(REFERENCE).join(format!("{name}.csv"))).unwrap();
            let meta = |k: &str| rec.meta(k).unwrap().trim().parse::<f64>().unwrap();
            assert_eq!(p.capsule.mu, meta("mu_N_per_mm"), "{name} mu");
            assert_eq!(p.capsule.gamma, Some(meta("gamma")), "{name} gamma");
            assert_eq!(p.capsule.offset, meta("offset_N"), "{name} offset");
            assert!(p.interior.is_none() && p.source.is_none());
        }
        let d = default_preset();
        let cap2 = bundled("cap2").unwrap();
        assert_eq!((d.capsule.mu, d.capsule.gamma), (cap2.capsule.mu, cap2.capsule.gamma));
        assert_eq!(d.interior().unwrap(), Demiray3d::spleen_default());
        let e = bundled("cap4").unwrap_err().to_string();
        assert!(e.contains("cap4") && e.contains("cap1"), "{e}");
    }

    #[test]
    fn indentation_curve_matches_the_independent_reference() {
        for name in ["cap1", "cap3"] {
            let p = bundled(name).unwrap();
            let rec = Recording::read(&Path::new(REFERENCE).join(format!("{name}.csv"))).unwrap();
            let curve = indentation_curve(&p, 16.0, 32).unwrap();
            assert_eq!(curve.depth_mm.len(), 32);
            for (d, f) in curve.depth_mm.iter().zip(&curve.force_n) {
                let k = rec.displacement_mm.iter().position(|r| (r - d).abs() < 1e-9).unwrap();
                let reference = rec.force_n[k];
                assert!((f - reference).abs() < 1e-7 * (1.0 + reference.abs()), "{name} d={d}: {f} vs {reference}");
            }
        }
        assert!(indentation_curve(&default_preset(), -1.0, 10).is_err());
        assert!(indentation_curve(&default_preset(), 10.0, 0).is_err());
    }

    #[test]
    fn live_edits_are_validated_and_leave_the_input_alone() {
        let p = bundled("cap1").unwrap();
        let q = with_parameter(&p, Parameter::CapsuleMu, 0.2).unwrap();
        assert_eq!(q.capsule.mu, 0.2);
        assert_eq!(p.capsule.mu, 0.174839);
        let q = with_parameter(&q, Parameter::CapsuleShape, 1.5).unwrap();
        assert_eq!(value(&q, Parameter::CapsuleShape), Some(1.5));
        let e = with_parameter(&p, Parameter::CapsuleMu, -1.0).unwrap_err();
        assert!(e.to_string().contains("capsule.mu_N_per_mm = -1: out of range"), "{e}");
        assert!(with_parameter(&p, Parameter::CapsuleShape, f64::NAN).is_err());
        // Interior: the defaults are written out on the first edit.
        let q = with_parameter(&p, Parameter::InteriorMu, 0.003).unwrap();
        let i = q.interior.unwrap();
        assert_eq!((i.mu, i.gamma, i.bulk), (0.003, 2.0, 0.2));
        assert_eq!(value(&q, Parameter::InteriorBulk), Some(0.2));
        // A bulk modulus below twice μ is not a solid the engine accepts.
        let e = with_parameter(&q, Parameter::InteriorBulk, 0.004).unwrap_err();
        assert!(e.to_string().contains("interior.bulk_N_per_mm2"), "{e}");
        let neo = Preset::new("n", LawKind::NeoHookean, &[0.05], 0.0);
        assert!(!Parameter::CapsuleShape.applies_to(LawKind::NeoHookean));
        assert_eq!(value(&neo, Parameter::CapsuleShape), None);
        assert!(with_parameter(&neo, Parameter::CapsuleShape, 1.0).is_err());
        for param in Parameter::ALL {
            let (lo, hi) = param.range(LawKind::FungDemiray);
            assert!(lo < hi);
        }
    }

    #[test]
    fn save_as_never_overwrites_without_confirmation() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mine.toml");
        let p = with_parameter(&default_preset(), Parameter::CapsuleMu, 0.05).unwrap();
        let saved = save_as(&p, "softer", &path, false).unwrap();
        assert_eq!(saved.name, "softer");
        let back = load(&path).unwrap();
        assert_eq!(back.capsule.mu, 0.05);
        assert_eq!(back.name, "softer");
        let e = save_as(&p, "again", &path, false).unwrap_err();
        assert!(e.to_string().contains("pass --force"), "{e}");
        assert_eq!(load(&path).unwrap().name, "softer");
        save_as(&p, "again", &path, true).unwrap();
        assert_eq!(load(&path).unwrap().name, "again");
        assert!(matches!(save_as(&p, "  ", &path, true), Err(PresetsError::BadName(_))));
    }

    #[test]
    fn source_recording_is_found_next_to_the_preset_or_reported() {
        let dir = tempfile::tempdir().unwrap();
        let rec = Recording::new(2.25, 22.35, vec![1.0, 2.0, 3.0], vec![0.1, 0.2, 0.4]);
        rec.write(&dir.path().join("run.csv"), false).unwrap();
        let mut p = default_preset();
        assert!(source_recording(&p, None).unwrap().is_none());
        p.source = Some(crate::io::preset::Source {
            recording: "run.csv".into(),
            sample: None,
            n_points: None,
            rms: None,
            probe_radius_mm: Some(2.0),
            clamp_radius_mm: Some(20.0),
        });
        let preset_file = dir.path().join("p.toml");
        let found = source_recording(&p, Some(&preset_file)).unwrap().unwrap();
        assert_eq!(found.force_n, vec![0.1, 0.2, 0.4]);
        assert_eq!(rig(&p), Geometry { probe_radius: 2.0, clamp_radius: 20.0 });
        let e = source_recording(&p, Some(Path::new("/nonexistent/p.toml"))).unwrap_err().to_string();
        assert!(e.contains("run.csv") && e.contains("/nonexistent/run.csv"), "{e}");
    }

    /// The `# key: value` metadata and the first row of a reference profile.
    fn reference_profile(name: &str) -> (Vec<(String, f64)>, Vec<f64>) {
        let text = std::fs::read_to_string(Path::new(REFERENCE).join(name)).unwrap();
        let meta = text
            .lines()
            .filter_map(|l| l.strip_prefix("# ")?.split_once(": "))
            .filter_map(|(k, v)| Some((k.to_string(), v.trim().parse().ok()?)))
            .collect();
        let first = text.lines().filter(|l| !l.starts_with('#')).nth(1).unwrap();
        (meta, first.split(',').map(|v| v.parse().unwrap()).collect())
    }

    #[test]
    fn damage_tension_is_the_seed_test_peak_and_scales_with_mu() {
        let cap2 = bundled("cap2").unwrap();
        let t = damage_tension(&cap2).unwrap();
        let law = cap2.law().unwrap();
        let a = Geometry::SEED_RIG.probe_radius;
        // The method against the independent reference solver at 14 mm
        // (its profile file): the same λ1* at the probe edge, and there
        // t1(λ1*, 1) is the profile's first-row t1.
        let (meta, edge) = reference_profile("cap2-profile-d14.csv");
        let get = |k: &str| meta.iter().find(|(m, _)| m == k).unwrap().1;
        let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-8)).unwrap();
        let l14 = solver.solve(14.0).unwrap().lambda1_probe;
        assert!((l14 / get("lambda1_at_probe") - 1.0).abs() < 1e-6, "λ1* {l14} vs {}", get("lambda1_at_probe"));
        let t14 = law.tensions(l14, 1.0).unwrap().t1;
        assert!((t14 / edge[5] - 1.0).abs() < 1e-5, "t1 at 14 mm {t14} vs reference {}", edge[5]);
        // The number at 16 mm, bounded by the reference recording alone: at
        // the probe edge R t1 sin η = Λ, so t1 = |Λ|/(a |sin η|) with
        // |Λ| = (force − offset)/2π at 16 mm; |sin η| ≤ 1, and |η| grows with
        // depth (0.53, 0.81, 1.01 rad at 6, 10, 14 mm in the profiles), so
        // |sin η(16)| > |sin η(14)|. An 18 % window from independent data.
        let rec = Recording::read(&Path::new(REFERENCE).join("cap2.csv")).unwrap();
        let i16 = rec.displacement_mm.iter().position(|&d| d == SEED_MAX_DEPTH_MM).unwrap();
        let offset: f64 = rec.meta("offset_N").unwrap().trim().parse().unwrap();
        let lambda_16 = (rec.force_n[i16] - offset) / (2.0 * std::f64::consts::PI);
        let (low, high) = (lambda_16 / a, lambda_16 / (a * get("eta_at_probe_rad").sin().abs()));
        eprintln!("cap2 damage tension {t:.6} N/mm, reference bounds [{low:.6}, {high:.6}]");
        assert!(t > low && t < high, "damage tension {t} outside [{low}, {high}]");
        // W scales linearly with μ, so does the tension at a fixed deformation.
        let stiffer = with_parameter(&cap2, Parameter::CapsuleMu, 2.0 * cap2.capsule.mu).unwrap();
        let t2 = damage_tension(&stiffer).unwrap();
        assert!((t2 / t - 2.0).abs() < 1e-6, "{t2} vs {t}");
        // The probe edge carries the largest tension of the whole profile.
        let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
        let sol = solver.solve(SEED_MAX_DEPTH_MM).unwrap();
        let profile = solver.profile(&sol, &solver.uniform_radii(100)).unwrap();
        let peak = profile.iter().map(|p| p.t1.max(p.t2)).fold(0.0, f64::max);
        assert!((peak - t).abs() < 1e-6 * t, "profile peak {peak} vs probe-edge {t}");
        let started = std::time::Instant::now();
        damage_tension(&bundled("cap1").unwrap()).unwrap();
        eprintln!("damage tension solve: {:.1} ms", started.elapsed().as_secs_f64() * 1e3);
    }
}
