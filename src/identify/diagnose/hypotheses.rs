//! The catalogue of left-out physics: each entry extends the elastic
//! Fung–Demiray indentation model (seed 000, Section 4.2, `f = 2π|Λ| + ε`) by
//! a few named physical parameters, with a one-line description, its
//! admissible ranges (and which bounds are physical), the measurement that
//! tells it from the others, and its place in the composition order
//! ([`Stage`]). This module owns the catalogue and the flattened sample set
//! ([`Samples`]); the forward model of any combination of entries lives in
//! [`super::compose`], the fitting in [`super::optimum`].

pub use super::elastic::{plate_stiffness, ElasticCore, Spline};
pub use super::relaxation::qlv_recursive;

use super::locate::Phase;

/// The samples of one or more recordings of one specimen, flattened.
#[derive(Debug, Clone)]
pub struct Samples {
    /// The clamped membrane's rig (unused when `bulk` is set).
    pub geometry: crate::mechanics::membrane::Geometry,
    /// A bulk indentation (sphere or punch on a thick specimen): the elastic
    /// core is then the bulk model, `E g(d)`, and the membrane-only entries
    /// (pre-tension, bending stiffness) do not apply.
    pub bulk: Option<crate::mechanics::bulk::BulkGeometry>,
    pub depth: Vec<f64>,
    pub force: Vec<f64>,
    pub time: Vec<f64>,
    pub cycle: Vec<u32>,
    pub phase: Vec<Phase>,
    /// Index ranges of each recording (series) in the flat arrays.
    pub series: Vec<std::ops::Range<usize>>,
    /// Ramp rate (mm/s) of each series, `None` without a time axis
    /// ([`super::rate::ramp_rate`]).
    pub rates: Vec<Option<f64>>,
}

/// The time scales a recording can resolve: the sampling interval and the
/// longest stretch of one phase (a hold, or a ramp when there is no hold).
#[derive(Debug, Clone, Copy)]
pub struct TimeScales {
    pub dt: f64,
    pub longest: f64,
}

impl Samples {
    /// No samples yet, on this rig.
    pub fn empty(
        geometry: crate::mechanics::membrane::Geometry,
        bulk: Option<crate::mechanics::bulk::BulkGeometry>,
    ) -> Samples {
        Samples {
            geometry,
            bulk,
            depth: vec![],
            force: vec![],
            time: vec![],
            cycle: vec![],
            phase: vec![],
            series: vec![],
            rates: vec![],
        }
    }
    pub fn len(&self) -> usize {
        self.depth.len()
    }
    pub fn is_empty(&self) -> bool {
        self.depth.is_empty()
    }
    pub fn max_depth(&self) -> f64 {
        self.depth.iter().copied().fold(0.0, f64::max)
    }
    /// Highest cycle index in any recording.
    pub fn cycles(&self) -> u32 {
        self.cycle.iter().copied().max().unwrap_or(1)
    }
    /// Whether the time axis carries information beyond a single ramp: a
    /// hold, an unloading leg, several cycles or recordings.
    pub fn has_time_structure(&self) -> bool {
        self.series.len() > 1 || self.phase.iter().any(|p| *p != Phase::Loading)
    }
    /// Whether the probe ever comes back below a depth it already reached
    /// (an unloading leg or a reload): what damage needs to show.
    pub fn revisits_depth(&self) -> bool {
        self.phase.contains(&Phase::Unloading)
    }
    /// Whether the depth varies at all (a constant depth determines no law).
    pub fn depth_varies(&self) -> bool {
        let (lo, hi) = self.depth.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &d| (a.min(d), b.max(d)));
        hi - lo > 1e-9 * hi.abs().max(1e-9)
    }
    /// Median sampling interval and the longest run of one phase, in seconds.
    pub fn time_scales(&self) -> TimeScales {
        let mut dts: Vec<f64> = vec![];
        let mut longest: f64 = 0.0;
        for r in &self.series {
            let mut start = r.start;
            for i in r.clone() {
                if i > r.start {
                    let dt = self.time[i] - self.time[i - 1];
                    if dt > 0.0 {
                        dts.push(dt);
                    }
                }
                if self.phase[i] != self.phase[start] || i + 1 == r.end {
                    longest = longest.max(self.time[i] - self.time[start]);
                    start = i;
                }
            }
        }
        dts.sort_by(|a, b| a.total_cmp(b));
        let dt = dts.get(dts.len() / 2).copied().unwrap_or(1.0);
        TimeScales { dt, longest: longest.max(10.0 * dt) }
    }
}

/// Where an entry acts in the forward model, in the order the effects
/// compose (see [`super::compose`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Maps the recorded depth to the membrane's depth.
    Kinematic,
    /// Changes the elastic law or its state (pre-stretch, softening, plate).
    Elastic,
    /// Convolves the elastic force with a relaxation function.
    Relaxation,
    /// Adds to the measured force.
    Additive,
}

/// The catalogue entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    None,
    ViscoelasticRelaxation,
    PowerLawRelaxation,
    Preconditioning,
    Damage,
    BendingStiffness,
    Pretension,
    SlackMembrane,
    DisplacementOffset,
    InstrumentCompliance,
    LoadCellDrift,
    RateDependence,
}

/// One extra parameter of an entry: name, admissible range, whether each
/// bound is physical (a value there is a meaningful answer, e.g. no
/// softening), starting values, finite-difference step.
#[derive(Debug, Clone)]
pub struct Extra {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    pub lo_physical: bool,
    pub hi_physical: bool,
    pub starts: Vec<f64>,
    pub step: f64,
}

impl Extra {
    fn new(name: &str, (lo, hi): (f64, f64), physical: (bool, bool), starts: &[f64], step: f64) -> Extra {
        Extra {
            name: name.to_string(),
            lo,
            hi,
            lo_physical: physical.0,
            hi_physical: physical.1,
            starts: starts.to_vec(),
            step,
        }
    }
}

/// Most Prony terms the relaxation entry tries.
pub const MAX_PRONY_TERMS: usize = 4;

impl Kind {
    pub const ALL: [Kind; 12] = [
        Kind::None,
        Kind::ViscoelasticRelaxation,
        Kind::PowerLawRelaxation,
        Kind::Preconditioning,
        Kind::Damage,
        Kind::BendingStiffness,
        Kind::Pretension,
        Kind::SlackMembrane,
        Kind::DisplacementOffset,
        Kind::InstrumentCompliance,
        Kind::LoadCellDrift,
        Kind::RateDependence,
    ];

    pub fn id(self) -> &'static str {
        match self {
            Kind::None => "none",
            Kind::ViscoelasticRelaxation => "viscoelastic_relaxation",
            Kind::PowerLawRelaxation => "power_law_relaxation",
            Kind::Preconditioning => "preconditioning",
            Kind::Damage => "damage",
            Kind::BendingStiffness => "bending_stiffness",
            Kind::Pretension => "pretension",
            Kind::SlackMembrane => "slack_membrane",
            Kind::DisplacementOffset => "displacement_offset",
            Kind::InstrumentCompliance => "instrument_compliance",
            Kind::LoadCellDrift => "load_cell_drift",
            Kind::RateDependence => "rate_dependence",
        }
    }

    pub fn from_id(id: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.id() == id)
    }

    pub fn stage(self) -> Stage {
        match self {
            Kind::DisplacementOffset | Kind::InstrumentCompliance => Stage::Kinematic,
            Kind::None
            | Kind::Preconditioning
            | Kind::Damage
            | Kind::BendingStiffness
            | Kind::Pretension
            | Kind::SlackMembrane
            | Kind::RateDependence => Stage::Elastic,
            Kind::ViscoelasticRelaxation | Kind::PowerLawRelaxation => Stage::Relaxation,
            Kind::LoadCellDrift => Stage::Additive,
        }
    }

    /// Entries that describe one mechanism two ways and never combine: the
    /// two relaxations, and pre-tension with slack (the clamped membrane's
    /// size against its free size, one way or the other). `rate_dependence` does combine with a relaxation
    /// (a rate-stiffened instantaneous modulus beside the relaxation): when
    /// it excluded them, relaxation on two rates with a second effect was
    /// first read as `rate_dependence`, and the search could then never
    /// add the relaxation (seed-7 evaluation, 2026-12-18: two compound
    /// cases ended at 13× and 18× the noise); the backward check now drops
    /// whichever no longer earns its place.
    pub fn excludes(self, other: Kind) -> bool {
        let clamp = |k: Kind| matches!(k, Kind::Pretension | Kind::SlackMembrane);
        self == other
            || (self.stage() == Stage::Relaxation && other.stage() == Stage::Relaxation)
            || (clamp(self) && clamp(other))
    }

    pub fn description(self) -> &'static str {
        match self {
            Kind::None => "elastic Fung–Demiray membrane with a force offset (the baseline)",
            Kind::ViscoelasticRelaxation => {
                "quasi-linear viscoelasticity (Fung): the elastic force relaxes with a Prony series, its number of terms chosen by the data"
            }
            Kind::PowerLawRelaxation => {
                "quasi-linear viscoelasticity with a power-law (fractional) relaxation G = 1 − g + g(1 + t/t0)^(−α)"
            }
            Kind::Preconditioning => "the tissue softens over repeated cycles: μ_c = μ[1 − s(1 − e^(−(c−1)/c0))]",
            Kind::Damage => {
                "Mullins-type damage: below the largest depth reached so far the tissue is softer, η = 1 − s(1 − U(d)/U(d_max))"
            }
            Kind::BendingStiffness => {
                "the wall resists bending: a clamped plate of rigidity D under a rigid punch adds a force linear in d"
            }
            Kind::Pretension => {
                "the membrane was pre-stretched by λ0 in its clamp (solved in the boundary value problem)"
            }
            Kind::SlackMembrane => {
                "the membrane was clamped slack (free radius A/λ0, λ0 < 1): no force until the probe draws it taut at depth d_t, then a tension-field start with the hoop wrinkled (solved in the boundary value problem)"
            }
            Kind::DisplacementOffset => "the contact point was misread: the membrane is reached at d = δ, not d = 0",
            Kind::InstrumentCompliance => {
                "the probe/load cell deflects: measured d = membrane depth + c·F (compliance c)"
            }
            Kind::LoadCellDrift => "the load cell's zero drifts linearly in time: f = … + ε + β t",
            Kind::RateDependence => {
                "power-law rate sensitivity across recordings: the apparent modulus of a recording at ramp rate v is μ (v/v₁)^m, v₁ the first recording's rate"
            }
        }
    }

    /// Extra parameters beyond `(mu, gamma, offset_N)`; a relaxation with
    /// `terms` Prony terms spreads its time constants over `scales`.
    pub fn extras(self, terms: usize, scales: TimeScales) -> Vec<Extra> {
        let (lt_lo, lt_hi) = ((scales.dt / 3.0).log10(), (10.0 * scales.longest).log10());
        match self {
            Kind::None => vec![],
            Kind::ViscoelasticRelaxation => {
                let mut v = vec![];
                // Starts spread log-uniformly from the sampling interval to the longest phase.
                let (a, b) = ((2.0 * scales.dt).log10(), scales.longest.log10());
                for k in 0..terms.max(1) {
                    let (g, lt) = prony_names(k);
                    let centre = if terms <= 1 { 0.5 * (a + b) } else { a + (b - a) * k as f64 / (terms - 1) as f64 };
                    v.push(Extra::new(g, (0.0, 0.95), (true, false), &[0.1, 0.3], 1e-5));
                    let starts: Vec<f64> =
                        if terms <= 1 { (0..5).map(|i| a + (b - a) * i as f64 / 4.0).collect() } else { vec![centre] };
                    v.push(Extra::new(lt, (lt_lo, lt_hi), (false, false), &starts, 1e-5));
                }
                v
            }
            Kind::PowerLawRelaxation => {
                let (a, b) = (scales.dt.log10(), scales.longest.log10());
                vec![
                    Extra::new("g", (0.0, 0.95), (true, false), &[0.2, 0.4], 1e-5),
                    Extra::new("log10_t0_s", (lt_lo, lt_hi), (false, false), &[a, 0.5 * (a + b)], 1e-5),
                    Extra::new("alpha", (0.02, 2.0), (false, false), &[0.2, 0.6], 1e-5),
                ]
            }
            Kind::Preconditioning => vec![
                Extra::new("s", (0.0, 0.95), (true, false), &[0.1, 0.25], 1e-5),
                Extra::new("c0", (0.2, 20.0), (false, false), &[0.5, 1.0, 3.0], 1e-5),
            ],
            Kind::Damage => vec![Extra::new("damage_s", (0.0, 0.95), (true, false), &[0.05, 0.15, 0.3], 1e-5)],
            Kind::BendingStiffness => {
                vec![Extra::new("D_N_mm", (0.0, 1e3), (true, false), &[0.0, 0.05, 0.2], 1e-6)]
            }
            Kind::Pretension => {
                vec![Extra::new("prestrain", (0.0, 0.5), (true, false), &[0.01, 0.03, 0.08], 1e-5)]
            }
            // The onset depth d_t (mm) for the seed rig's span; `Model::new`
            // scales the range and starts to the rig's.
            Kind::SlackMembrane => {
                vec![Extra::new("slack_depth_mm", (0.0, 8.0), (true, false), &[0.3, 1.0, 2.5, 5.0], 1e-5)]
            }
            Kind::DisplacementOffset => {
                vec![Extra::new("delta_mm", (-5.0, 5.0), (false, false), &[-1.5, -0.5, 0.5, 1.5], 1e-5)]
            }
            Kind::InstrumentCompliance => {
                vec![Extra::new("c_mm_per_N", (0.0, 20.0), (true, false), &[0.1, 0.4, 1.0, 3.0], 1e-5)]
            }
            Kind::LoadCellDrift => vec![Extra::new("drift_N_per_s", (-1.0, 1.0), (false, false), &[0.0], 1e-8)],
            Kind::RateDependence => {
                vec![Extra::new("rate_exponent", (0.0, 1.0), (true, false), &[0.02, 0.1, 0.3], 1e-5)]
            }
        }
    }

    /// The parameter whose recovery the blind evaluation checks.
    pub fn main_param(self) -> Option<&'static str> {
        match self {
            Kind::None => None,
            Kind::ViscoelasticRelaxation => Some("g_total"),
            Kind::PowerLawRelaxation => Some("g"),
            Kind::Preconditioning => Some("softening_last"),
            Kind::Damage => Some("damage_s"),
            Kind::BendingStiffness => Some("D_N_mm"),
            Kind::Pretension => Some("prestrain"),
            Kind::SlackMembrane => Some("slack_depth_mm"),
            Kind::DisplacementOffset => Some("delta_mm"),
            Kind::InstrumentCompliance => Some("c_mm_per_N"),
            Kind::LoadCellDrift => Some("drift_N_per_s"),
            Kind::RateDependence => Some("rate_exponent"),
        }
    }

    /// Whether the samples can show this effect at all.
    pub fn applicable(self, s: &Samples) -> bool {
        match self {
            Kind::ViscoelasticRelaxation | Kind::PowerLawRelaxation => s.has_time_structure(),
            Kind::Preconditioning => s.cycles() >= 3,
            Kind::Damage => s.revisits_depth(),
            Kind::LoadCellDrift => s.phase.contains(&Phase::Hold) || s.cycles() >= 2,
            Kind::Pretension | Kind::SlackMembrane | Kind::BendingStiffness => s.bulk.is_none(),
            Kind::RateDependence => super::rate::not_applicable(&s.rates).is_none(),
            _ => true,
        }
    }

    /// [`Kind::description`] for these samples: a bulk rig has a specimen,
    /// not a membrane, and its baseline is the bulk model.
    pub fn describe(self, s: &Samples) -> String {
        match (s.bulk, self) {
            (None, _) => self.description().to_string(),
            (Some(_), Kind::None) => {
                "elastic bulk indentation (the model of `keyhole fit`) with a force offset (the baseline)".to_string()
            }
            (Some(_), _) => self.description().replace("membrane", "specimen"),
        }
    }

    /// The measurement that tells this entry from the others.
    pub fn telltale(self) -> &'static str {
        match self {
            Kind::None => "",
            Kind::ViscoelasticRelaxation | Kind::PowerLawRelaxation => {
                "a hold at constant depth (relaxation) or a second probe rate"
            }
            Kind::Preconditioning => {
                "repeated cycles with a rest between them (softening persists, relaxation recovers)"
            }
            Kind::Damage => "a reload beyond the previous largest depth (virgin stiffness returns there)",
            Kind::BendingStiffness => "dense data below 3 mm and a thicker or thinner wall of the same tissue",
            Kind::Pretension => "the sample's free size before clamping, or data below 3 mm",
            Kind::SlackMembrane => {
                "the sample's free size before clamping, or radial wrinkles near the clamp seen at first contact"
            }
            Kind::DisplacementOffset => "an independent contact detection (force threshold or imaging at touch-down)",
            Kind::InstrumentCompliance => "a push against a rigid surface to calibrate the rig's deflection",
            Kind::LoadCellDrift => "the load cell's reading with the probe lifted off at the end",
            Kind::RateDependence => {
                "a hold at constant depth (a rate-dependent modulus alone predicts no relaxation) or a third rate (log force against log rate is a straight line)"
            }
        }
    }
}

/// Names of the `k`-th Prony term's weight and log time constant (the first
/// keeps the one-term names `g`, `log10_tau_s`).
pub fn prony_names(k: usize) -> (&'static str, &'static str) {
    const G: [&str; 6] = ["g", "g2", "g3", "g4", "g5", "g6"];
    const T: [&str; 6] =
        ["log10_tau_s", "log10_tau2_s", "log10_tau3_s", "log10_tau4_s", "log10_tau5_s", "log10_tau6_s"];
    (G[k.min(5)], T[k.min(5)])
}

/// Bounds of `(mu, gamma, offset_N)`: none of them is physical.
pub const BASE_BOUNDS: [(f64, f64); 3] = [(1e-6, 100.0), (0.0, 20.0), (-10.0, 10.0)];

/// Names of the base parameters.
pub const BASE_NAMES: [&str; 3] = ["mu", "gamma", "offset_N"];

/// Names of every parameter of a single entry (one Prony term), in θ order.
pub fn param_names(kind: Kind) -> Vec<String> {
    let scales = TimeScales { dt: 1.0, longest: 10.0 };
    let mut v: Vec<String> = BASE_NAMES.iter().map(|s| s.to_string()).collect();
    v.extend(kind.extras(1, scales).into_iter().map(|e| e.name));
    v
}
