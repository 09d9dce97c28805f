//! The forward model of any combination of catalogue entries, composed in the
//! physical order of [`Stage`]: kinematic effects map the recorded depth to
//! the membrane's (contact-point offset `d − δ`, then the rig's deflection
//! `d = d_m + cF`); the elastic law, with pre-stretch, bending, cycle
//! softening (preconditioning), the recording's rate factor
//! (`rate_dependence`, [`super::rate`]) and damage, gives the elastic force; the
//! relaxation convolves it (Prony or power law, [`super::relaxation`]); the
//! force offset and the load cell's drift add last. This module owns the
//! parameter layout of a combination ([`Model`]) and its prediction; it must
//! not choose starts or score.

use super::elastic::{at, membrane_depth, plate_stiffness, ElasticCore};
use super::hypotheses::{Extra, Kind, Samples, Stage, BASE_BOUNDS, BASE_NAMES};
use super::relaxation::{power_law_terms, qlv_prony};
use crate::identify::fit::FitError;
use crate::mechanics::membrane::Geometry;
use std::cell::Cell;

/// One parameter of a combination: the entry's own description of it
/// (bounds, which bound is physical, starts, step) and the entry it belongs
/// to (`Kind::None` for μ, γ, ε). It reads as its [`Extra`].
#[derive(Debug, Clone)]
pub struct Param {
    pub spec: Extra,
    pub owner: Kind,
}

impl std::ops::Deref for Param {
    type Target = Extra;
    fn deref(&self) -> &Extra {
        &self.spec
    }
}

/// Positions of each entry's parameters in θ.
#[derive(Debug, Clone, Default)]
struct Slots {
    delta: Option<usize>,
    compliance: Option<usize>,
    prestrain: Option<usize>,
    slack: Option<usize>,
    plate: Option<usize>,
    precond: Option<(usize, usize)>,
    damage: Option<usize>,
    prony: Vec<(usize, usize)>,
    power: Option<(usize, usize, usize)>,
    drift: Option<usize>,
    rate: Option<usize>,
}

/// A combination of catalogue entries as one forward model over the samples.
pub struct Model<'s> {
    /// The entries, in composition order (the baseline is the empty list).
    pub effects: Vec<Kind>,
    /// Prony terms when [`Kind::ViscoelasticRelaxation`] is present.
    pub terms: usize,
    pub samples: &'s Samples,
    pub core: ElasticCore,
    pub params: Vec<Param>,
    slots: Slots,
    t_max: f64,
    /// Samples predicted so far by [`Model::predict_all`]: the work a fit of
    /// this model cost, which the search's budget counts.
    predicted: Cell<u64>,
}

/// A bulk rig's parameters at its own scale: γ has no role (held at 0),
/// the contact offset is searched within ±half the deepest sample, and the
/// rig compliance starts where it would shift the depth by 1–30 % at the
/// largest force (the membrane's starts are for 10 mm depths and 0.1 N).
fn bulk_scales(params: &mut [Param], s: &Samples) {
    let d = s.max_depth().max(1e-6);
    let f = s.force.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
    params[1].spec.lo = 0.0;
    params[1].spec.hi = 0.0;
    for p in params.iter_mut() {
        match p.owner {
            Kind::DisplacementOffset => {
                p.spec.lo = -0.5 * d;
                p.spec.hi = 0.5 * d;
                p.spec.starts = vec![-0.1 * d, -0.03 * d, 0.03 * d, 0.1 * d];
                p.spec.step = 1e-6 * d;
            }
            Kind::InstrumentCompliance => {
                p.spec.hi = p.spec.hi.max(10.0 * d / f);
                p.spec.starts = [0.01, 0.03, 0.1, 0.3].iter().map(|k| k * d / f).collect();
                p.spec.step = 1e-6 * d / f;
            }
            _ => {}
        }
    }
}

impl<'s> Model<'s> {
    pub fn new(effects: &[Kind], terms: usize, samples: &'s Samples) -> Model<'s> {
        let mut effects: Vec<Kind> = effects.iter().copied().filter(|k| *k != Kind::None).collect();
        effects.sort_by_key(|k| (k.stage(), *k));
        effects.dedup();
        let scales = samples.time_scales();
        let mut params: Vec<Param> = BASE_NAMES
            .iter()
            .zip(BASE_BOUNDS)
            .enumerate()
            .map(|(i, (n, (lo, hi)))| Param {
                spec: Extra {
                    name: n.to_string(),
                    lo,
                    hi,
                    lo_physical: i == 1,
                    hi_physical: false,
                    starts: vec![],
                    step: 0.0,
                },
                owner: Kind::None,
            })
            .collect();
        let mut slots = Slots::default();
        for &k in &effects {
            let first = params.len();
            for e in k.extras(terms, scales) {
                params.push(Param { spec: e, owner: k });
            }
            match k {
                Kind::None => {}
                Kind::DisplacementOffset => slots.delta = Some(first),
                Kind::InstrumentCompliance => slots.compliance = Some(first),
                Kind::Pretension => slots.prestrain = Some(first),
                Kind::SlackMembrane => slots.slack = Some(first),
                Kind::BendingStiffness => slots.plate = Some(first),
                Kind::Preconditioning => slots.precond = Some((first, first + 1)),
                Kind::Damage => slots.damage = Some(first),
                Kind::ViscoelasticRelaxation => {
                    slots.prony = (0..terms.max(1)).map(|j| (first + 2 * j, first + 2 * j + 1)).collect()
                }
                Kind::PowerLawRelaxation => slots.power = Some((first, first + 1, first + 2)),
                Kind::LoadCellDrift => slots.drift = Some(first),
                Kind::RateDependence => slots.rate = Some(first),
            }
        }
        if samples.bulk.is_some() {
            bulk_scales(&mut params, samples);
        } else {
            // The slack onset's range and starts scale with the rig's span (the
            // catalogue's are for the seed rig's 20.1 mm).
            let g = samples.geometry;
            let k =
                (g.clamp_radius - g.probe_radius) / (Geometry::SEED_RIG.clamp_radius - Geometry::SEED_RIG.probe_radius);
            for p in params.iter_mut().filter(|p| p.owner == Kind::SlackMembrane) {
                p.spec.hi *= k;
                p.spec.starts.iter_mut().for_each(|v| *v *= k);
                p.spec.step *= k;
            }
        }
        let t_max = samples.series.iter().map(|r| samples.time[r.end - 1] - samples.time[r.start]).fold(1e-9, f64::max);
        Model {
            terms: if effects.contains(&Kind::ViscoelasticRelaxation) { terms.max(1) } else { 0 },
            effects,
            samples,
            core: ElasticCore::of(samples),
            params,
            slots,
            t_max,
            predicted: Cell::new(0),
        }
    }

    /// Samples predicted so far (one [`Model::predict_all`] counts every sample).
    pub fn work(&self) -> u64 {
        self.predicted.get()
    }

    pub fn names(&self) -> Vec<String> {
        self.params.iter().map(|p| p.name.clone()).collect()
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// Holds the force offset at zero (a load cell tared at contact).
    pub fn fix_offset_zero(mut self) -> Self {
        self.params[2].spec.lo = 0.0;
        self.params[2].spec.hi = 0.0;
        self
    }

    /// Clamps θ into the admissible box (a non-finite entry to its lower bound).
    pub fn project(&self, theta: &mut [f64]) {
        for (t, p) in theta.iter_mut().zip(&self.params) {
            *t = if t.is_finite() { t.clamp(p.lo, p.hi) } else { p.lo.max(0.0).min(p.hi) };
        }
        // The relaxing fraction of all terms together stays below 0.95.
        let g_sum: f64 = self.slots.prony.iter().map(|&(g, _)| theta[g]).sum();
        if g_sum > 0.95 {
            for &(g, _) in &self.slots.prony {
                theta[g] *= 0.95 / g_sum;
            }
        }
    }

    /// The relaxation terms `(g_k, τ_k)` of θ (empty when nothing relaxes).
    pub fn relaxation_terms(&self, theta: &[f64]) -> Vec<(f64, f64)> {
        if let Some((g, t0, a)) = self.slots.power {
            return power_law_terms(theta[g], 10f64.powf(theta[t0]), theta[a], self.t_max);
        }
        self.slots.prony.iter().map(|&(g, lt)| (theta[g], 10f64.powf(theta[lt]))).collect()
    }

    /// Predicted force at every sample, composed in the order of the module doc.
    pub fn predict_all(&self, theta: &[f64]) -> Result<Vec<f64>, FitError> {
        let s = self.samples;
        self.predicted.set(self.predicted.get() + s.len() as u64);
        let sl = &self.slots;
        let (mu, gamma, eps) = (theta[0], theta[1], theta[2]);
        let lambda0 = sl.prestrain.map_or(1.0, |i| 1.0 + theta[i]);
        let u = match sl.slack {
            Some(i) => self.core.unit_slack(gamma, theta[i])?,
            None => self.core.unit(gamma, lambda0)?,
        };
        let k_plate = sl.plate.map_or(0.0, |i| plate_stiffness(theta[i], s.geometry));
        let delta = sl.delta.map_or(0.0, |i| theta[i]);
        let mut fe = vec![0.0; s.len()];
        // The whole elastic response (membrane and plate) scales with the rate.
        let rate_factor = super::rate::factors(&s.rates, sl.rate.map_or(0.0, |i| theta[i]));
        // Damage remembers the largest membrane depth reached so far, across
        // the recordings of one specimen (taken in the order given).
        let (mut d_max, mut u_max) = (0.0f64, 0.0f64);
        for (ri, r) in s.series.iter().enumerate() {
            let rf = rate_factor.get(ri).copied().unwrap_or(1.0);
            let k_plate = k_plate * rf;
            // The last sample's membrane depth over measured depth, to start the next.
            let mut ratio = f64::NAN;
            for i in r.clone() {
                let scale = rf
                    * match sl.precond {
                        Some((a, b)) => {
                            let c = s.cycle[i].max(1) as f64;
                            mu * (1.0 - theta[a] * (1.0 - (-(c - 1.0) / theta[b]).exp()))
                        }
                        None => mu,
                    };
                let mut dm = s.depth[i] - delta;
                if let Some(ci) = sl.compliance {
                    let measured = dm;
                    dm = membrane_depth(&u, scale, k_plate, theta[ci], measured, ratio * measured);
                    if measured > 0.0 {
                        ratio = dm / measured;
                    }
                }
                let ui = at(&u, dm);
                let mut f = scale * ui + k_plate * dm.max(0.0);
                if let Some(di) = sl.damage {
                    if dm >= d_max {
                        d_max = dm;
                        u_max = ui;
                    } else if u_max > 0.0 {
                        f *= 1.0 - theta[di] * (1.0 - ui / u_max);
                    }
                }
                fe[i] = f;
            }
        }
        let terms = self.relaxation_terms(theta);
        let mut out = if terms.is_empty() {
            fe
        } else {
            let mut out = vec![0.0; s.len()];
            for r in &s.series {
                let f = qlv_prony(&s.time[r.clone()], &fe[r.clone()], &terms);
                out[r.clone()].copy_from_slice(&f);
            }
            out
        };
        let drift = sl.drift.map_or(0.0, |i| theta[i]);
        for r in &s.series {
            let t0 = s.time[r.start];
            for i in r.clone() {
                out[i] += eps + drift * (s.time[i] - t0);
            }
        }
        if out.iter().any(|v| !v.is_finite()) {
            return Err(FitError::NoConvergence("the model's force is not finite at these parameters".into()));
        }
        Ok(out)
    }

    /// Finite-difference step of parameter `k` at θ.
    pub fn step(&self, k: usize, theta: &[f64]) -> f64 {
        match k {
            0 => 1e-6 * theta[0].abs().max(1e-6),
            1 => 1e-4 * theta[1].abs().max(0.05),
            2 => 1e-3,
            _ => self.params[k].step,
        }
    }

    /// Whether this combination's stages say anything about time.
    pub fn relaxes(&self) -> bool {
        self.effects.iter().any(|k| k.stage() == Stage::Relaxation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::diagnose::locate::Phase;
    use crate::mechanics::membrane::Geometry;

    fn ramp_hold() -> Samples {
        let n = 200;
        let time: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        let depth: Vec<f64> = time.iter().map(|&t| (t * 2.0).min(10.0)).collect();
        let phase = super::super::locate::phases(&depth);
        Samples {
            geometry: Geometry::SEED_RIG,
            bulk: None,
            depth,
            force: vec![0.0; n],
            time,
            cycle: vec![1; n],
            phase,
            series: std::iter::once(0..n).collect(),
            rates: vec![Some(2.0)],
        }
    }

    /// Every entry at its "no effect" value predicts the baseline exactly,
    /// and the composition order puts kinematics first and drift last.
    #[test]
    fn entries_at_their_null_values_are_the_baseline() {
        let s = ramp_hold();
        assert!(s.phase.contains(&Phase::Hold));
        let base = Model::new(&[], 0, &s);
        let f0 = base.predict_all(&[0.2, 2.0, 0.01]).unwrap();
        let all = [
            Kind::LoadCellDrift,
            Kind::ViscoelasticRelaxation,
            Kind::Damage,
            Kind::InstrumentCompliance,
            Kind::DisplacementOffset,
            Kind::Pretension,
            Kind::BendingStiffness,
            Kind::RateDependence,
        ];
        // Slack excludes pre-tension: its null value is checked on its own.
        let slack = Model::new(&[Kind::SlackMembrane, Kind::Damage], 0, &s);
        let fs = slack.predict_all(&[0.2, 2.0, 0.01, 0.0, 0.0]).unwrap();
        for (a, b) in fs.iter().zip(&f0) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        let m = Model::new(&all, 2, &s);
        assert_eq!(m.effects[0].stage(), Stage::Kinematic);
        assert_eq!(*m.effects.last().unwrap(), Kind::LoadCellDrift);
        let mut theta = vec![0.2, 2.0, 0.01];
        for p in &m.params[3..] {
            theta.push(if p.name.starts_with("log10") { 1.0 } else { 0.0 });
        }
        let f = m.predict_all(&theta).unwrap();
        for (a, b) in f.iter().zip(&f0) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    /// Two recordings of one ramp, the second 10× faster: with
    /// `rate_dependence` the second's elastic force (offset aside) is the
    /// first's times 10^m, with a compliant rig as well (the membrane depth
    /// then differs, so only the plain case is compared sample by sample).
    #[test]
    fn the_rate_factor_scales_each_recording_by_its_rate() {
        let one = ramp_hold();
        let mut s = one.clone();
        let n = one.len();
        s.depth.extend_from_slice(&one.depth);
        s.force.extend_from_slice(&one.force);
        s.time.extend(one.time.iter().map(|t| t / 10.0));
        s.cycle.extend_from_slice(&one.cycle);
        s.phase.extend_from_slice(&one.phase);
        s.series.push(n..2 * n);
        s.rates = vec![Some(2.0), Some(20.0)];
        let m = Model::new(&[Kind::RateDependence], 0, &s);
        assert_eq!(m.effects[0].stage(), Stage::Elastic);
        let f = m.predict_all(&[0.2, 2.0, 0.0, 0.1]).unwrap();
        let k = 10f64.powf(0.1);
        for i in 0..n {
            assert!((f[n + i] - k * f[i]).abs() <= 1e-12 * f[i].abs().max(1e-12), "{i}: {} vs {}", f[n + i], k * f[i]);
        }
        let mc = Model::new(&[Kind::RateDependence, Kind::InstrumentCompliance], 0, &s);
        let mut theta = vec![0.2, 2.0, 0.0, 0.0, 0.0];
        theta[mc.index("rate_exponent").unwrap()] = 0.1;
        theta[mc.index("c_mm_per_N").unwrap()] = 0.5;
        let fc = mc.predict_all(&theta).unwrap();
        assert!(fc[2 * n - 1] > fc[n - 1] && fc[2 * n - 1] < k * fc[n - 1], "{} {}", fc[2 * n - 1], fc[n - 1]);
    }
}
