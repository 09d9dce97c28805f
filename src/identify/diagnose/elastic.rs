//! The elastic core of every catalogue model: unit-modulus Fung–Demiray
//! indentation curves solved by [`crate::mechanics::membrane::IndentationSolver`]
//! on a depth grid and interpolated by a natural cubic spline
//! ([`ElasticCore`], [`Spline`]; for a bulk rig, the bulk model's force
//! per unit Young's modulus instead), the clamped-plate bending stiffness
//! ([`plate_stiffness`]) and the membrane depth behind a compliant rig. This
//! module owns these curves; it must not fit, score or choose between
//! entries.

use crate::identify::fit::FitError;
use crate::mechanics::bulk::BulkGeometry;
use crate::mechanics::material::FungDemiray;
use crate::mechanics::membrane::{Geometry, IndentationSolver, Prestretched, SlackIndentation, SolverOptions};
use std::cell::RefCell;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::rc::Rc;

/// Stiffness `k = F/w` (N/mm) of a clamped circular plate of rigidity `D`
/// (N·mm) and radius `A`, loaded through a rigid flat punch of radius `a`
/// bonded to it (zero slope at `r = a` and `r = A`).
///
/// Kirchhoff plate theory, axisymmetric bending (Timoshenko & Woinowsky-Krieger,
/// *Theory of Plates and Shells*, 2nd ed., §§15–18): with shear `Q = F/(2πr)`
/// the slope is `φ = C2/r + 2C3 r + k(2r ln r + r)`, `k = F/(8πD)`; the two
/// zero-slope conditions fix `C2, C3`, and the punch deflection is
/// `w = −∫_a^A φ dr = −[C2 ln(A/a) + C3(A² − a²) + k(A² ln A − a² ln a)]`.
/// For `a → 0` this is the point-loaded clamped plate `w = F A²/(16πD)`.
/// Added to the membrane force (superposition of bending and stretching),
/// it is the small-deflection correction that seed 001 (Liu et al.) points
/// to when its membrane model under-predicts forces below about 15 % approach.
pub fn plate_stiffness(d_rigidity: f64, geometry: Geometry) -> f64 {
    let big_a = geometry.clamp_radius;
    let beta = geometry.probe_radius / big_a;
    // Work at A = 1 (w scales as A²) with F = 1.
    let k = 1.0 / (8.0 * PI);
    let (a, la) = (beta, beta.ln());
    let c3 = -k * (1.0 - a * a * (2.0 * la + 1.0)) / (2.0 * (1.0 - a * a));
    let c2 = -2.0 * c3 - k;
    let w_hat = -(c2 * (-la) + c3 * (1.0 - a * a) + k * (-a * a * la));
    d_rigidity / (w_hat * big_a * big_a)
}

/// Natural cubic spline through `(x_i, y_i)`, `x` ascending.
#[derive(Debug, Clone)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
    /// `(x_0, 1/h)` when the nodes are evenly spaced (the elastic core's
    /// grid): the interval of `t` is then found by one division instead of
    /// a binary search, in the diagnosis's innermost loop.
    uniform: Option<(f64, f64)>,
}

impl Spline {
    pub fn natural(x: Vec<f64>, y: Vec<f64>) -> Spline {
        let n = x.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the second derivatives (Thomas algorithm).
            let mut c = vec![0.0; n];
            let mut d = vec![0.0; n];
            for i in 1..n - 1 {
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                let rhs = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
                let diag = 2.0 * (h0 + h1) - h0 * c[i - 1];
                c[i] = h1 / diag;
                d[i] = (rhs - h0 * d[i - 1]) / diag;
            }
            for i in (1..n - 1).rev() {
                m[i] = d[i] - c[i] * m[i + 1];
            }
        }
        let uniform = (n >= 2)
            .then(|| (x[0], (x[n - 1] - x[0]) / (n - 1) as f64))
            .filter(|&(x0, h)| {
                h > 0.0 && x.iter().enumerate().all(|(i, &v)| (v - (x0 + h * i as f64)).abs() <= 1e-12 * h * n as f64)
            })
            .map(|(x0, h)| (x0, 1.0 / h));
        Spline { x, y, m, uniform }
    }

    /// Index `i` of the interval `[x_i, x_{i+1}]` that holds `t` (the first
    /// or last one beyond the nodes).
    fn interval(&self, t: f64) -> usize {
        let n = self.x.len();
        if let Some((x0, inv_h)) = self.uniform {
            let guess = ((t - x0) * inv_h).floor();
            if guess.is_finite() {
                let mut i = (guess.max(0.0) as usize).min(n - 2);
                // Rounding of the division: settle on the node either side.
                while i > 0 && self.x[i] > t {
                    i -= 1;
                }
                while i + 2 < n && self.x[i + 1] <= t {
                    i += 1;
                }
                return i;
            }
        }
        match self.x.partition_point(|&v| v <= t) {
            0 => 0,
            k if k >= n => n - 2,
            k => k - 1,
        }
    }

    /// Value and slope at `t` (clamped to the node range; linear beyond it).
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let i = self.interval(t);
        let h = self.x[i + 1] - self.x[i];
        let (a, b) = ((self.x[i + 1] - t) / h, (t - self.x[i]) / h);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let f = a * self.y[i] + b * self.y[i + 1] + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let df = (self.y[i + 1] - self.y[i]) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        (f, df)
    }
}

/// Unit-modulus indentation curves `U(d; γ, λ0) = f/μ`, solved on a depth
/// grid at nodes of `(γ, λ0)` and interpolated between them.
///
/// Every model is linear in `μ` (all laws scale with their modulus), so one
/// unit curve per `(γ, λ0)` serves every sample. The boundary value problem
/// is solved only at nodes `γ = k·`[`GAMMA_STEP`], `λ0 = 1 + m·`[`PRESTRAIN_STEP`]
/// (each node once per thread, shared by every model of a diagnosis), and a
/// curve between nodes is the four-point (Lagrange cubic) interpolation in
/// each of γ and λ0 — an error of order `h⁴ ∂⁴U/∂γ⁴ / 24`, at most 4e-6 of
/// the largest force for these steps (near γ = 0, where the stencil is
/// one-sided; `tests::interpolation_between_nodes_matches_a_direct_solve`),
/// far below any recording's noise — so a fit that moves γ costs no new
/// solve. The γ step was 0.125 until 2026-12-18: 4.2e-5 of the force off at
/// γ = 0.04.
#[derive(Debug)]
pub struct ElasticCore {
    pub geometry: Geometry,
    /// A bulk rig: the unit curve is then the bulk model's force per unit
    /// Young's modulus, the same for every `(γ, λ0)`.
    pub bulk: Option<BulkGeometry>,
    grid: Vec<f64>,
    options: SolverOptions,
    cache: RefCell<HashMap<(u64, u64), Rc<Spline>>>,
}

/// Grid nodes of the elastic core. 97 nodes over the range keep the spline
/// error near 1e-7 of the force, far below any realistic noise.
const CORE_NODES: usize = 97;
/// Grid nodes of a bulk core. The bulk model is closed-form, so nodes are
/// cheap; this many keep the spline within 1e-4 of the force at the
/// deepest sample, where the sphere's `d^{3/2}` start and the kinks of the
/// piecewise-linear large-deformation factor are hardest to follow
/// (`tests::a_bulk_core_follows_the_bulk_model`).
const BULK_NODES: usize = 385;
/// Node spacing in γ.
pub const GAMMA_STEP: f64 = 0.0625;
/// Node spacing in the pre-strain λ0 − 1.
pub const PRESTRAIN_STEP: f64 = 0.005;
/// Node spacing in a slack membrane's onset depth `d_t` (mm), the
/// parameter of `slack_membrane` ([`ElasticCore::unit_slack`]).
pub const SLACK_STEP: f64 = 0.25;

type NodeKey = (u64, u64, u64, i64, i64);

thread_local! {
    /// Solved node curves, keyed by rig, depth range and node indices.
    static NODES: RefCell<HashMap<NodeKey, Rc<Vec<f64>>>> = RefCell::new(HashMap::new());
}

/// Four-point Lagrange stencil around `x / h` that stays at indices ≥ 0:
/// first index and weights.
fn stencil(x: f64, h: f64) -> (i64, [f64; 4]) {
    let u = x / h;
    let first = (u.floor() as i64 - 1).max(0);
    let mut w = [0.0; 4];
    for (a, wa) in w.iter_mut().enumerate() {
        let xa = (first + a as i64) as f64;
        let mut l = 1.0;
        for b in 0..4 {
            if b != a {
                let xb = (first + b as i64) as f64;
                l *= (u - xb) / (xa - xb);
            }
        }
        *wa = l;
    }
    (first, w)
}

impl ElasticCore {
    /// A core covering depths up to `max_depth` (plus room for a contact-point
    /// shift of the displacement-offset entry).
    pub fn new(geometry: Geometry, max_depth: f64) -> ElasticCore {
        let top = (max_depth + 5.5) * 1.02;
        let grid = (0..CORE_NODES).map(|i| top * i as f64 / (CORE_NODES - 1) as f64).collect();
        ElasticCore {
            geometry,
            bulk: None,
            grid,
            options: SolverOptions::with_rtol(1e-9),
            cache: RefCell::new(HashMap::new()),
        }
    }

    /// The core of a sample set: the membrane's, or for a bulk rig the bulk
    /// model on a grid to three times the deepest sample (bulk depths are
    /// a fraction of a millimetre to a few; the contact-offset entry stays
    /// within that range).
    pub fn of(s: &super::hypotheses::Samples) -> ElasticCore {
        match s.bulk {
            None => ElasticCore::new(s.geometry, s.max_depth()),
            Some(b) => {
                let top = 3.0 * s.max_depth().max(1e-6);
                let grid = (0..BULK_NODES).map(|i| top * i as f64 / (BULK_NODES - 1) as f64).collect();
                ElasticCore { bulk: Some(b), grid, ..ElasticCore::new(s.geometry, s.max_depth()) }
            }
        }
    }

    /// The solved curve at node `(k, m)`: `γ = k h_γ`, `λ0 = 1 + m h_λ`.
    fn node(&self, k: i64, m: i64) -> Result<Rc<Vec<f64>>, FitError> {
        let key = (
            self.geometry.probe_radius.to_bits(),
            self.geometry.clamp_radius.to_bits(),
            self.grid[CORE_NODES - 1].to_bits(),
            k,
            m,
        );
        if let Some(v) = NODES.with(|n| n.borrow().get(&key).cloned()) {
            return Ok(v);
        }
        let (gamma, lambda0) = (k as f64 * GAMMA_STEP, 1.0 + m as f64 * PRESTRAIN_STEP);
        let law = FungDemiray::new(1.0, gamma)?;
        let depths = &self.grid[1..];
        let sols = if m == 0 {
            IndentationSolver::new(&law, self.geometry, self.options)?.solve_curve(depths)?
        } else if m < 0 {
            // A slack node, on the grid shifted by its onset depth (capped at the rig's deepest).
            let onset = -m as f64 * SLACK_STEP;
            let limit = self.geometry.max_depth();
            let shifted: Vec<f64> = depths.iter().map(|x| (onset + x).min(limit)).collect();
            SlackIndentation::with_onset(&law, onset, self.geometry, self.options)?.solve_curve(&shifted)?
        } else {
            let pre = Prestretched::new(&law, lambda0)?;
            IndentationSolver::new(&pre, self.geometry, self.options)?.solve_curve(depths)?
        };
        let mut y = vec![0.0];
        y.extend(sols.iter().map(|s| s.force));
        let v = Rc::new(y);
        NODES.with(|n| {
            let mut n = n.borrow_mut();
            if n.len() > 4096 {
                n.clear();
            }
            n.insert(key, v.clone());
        });
        Ok(v)
    }

    pub fn unit(&self, gamma: f64, lambda0: f64) -> Result<Rc<Spline>, FitError> {
        if let Some(b) = self.bulk {
            if let Some(s) = self.cache.borrow().get(&(0, 0)) {
                return Ok(s.clone());
            }
            let y = self.grid.iter().map(|&d| crate::mechanics::bulk::force_per_modulus(&b, d)).collect();
            let spline = Rc::new(Spline::natural(self.grid.clone(), y));
            self.cache.borrow_mut().insert((0, 0), spline.clone());
            return Ok(spline);
        }
        let key = (gamma.to_bits(), lambda0.to_bits());
        if let Some(s) = self.cache.borrow().get(&key) {
            return Ok(s.clone());
        }
        if !(gamma >= 0.0 && gamma.is_finite() && lambda0 >= 1.0 && lambda0.is_finite()) {
            return Err(FitError::NoConvergence(format!("γ = {gamma}, λ0 = {lambda0} outside the law's range")));
        }
        let m = if lambda0 == 1.0 { (0, [1.0, 0.0, 0.0, 0.0]) } else { stencil(lambda0 - 1.0, PRESTRAIN_STEP) };
        let y = self.blend(gamma, m, 1)?;
        Ok(self.remember(key, Spline::natural(self.grid.clone(), y)))
    }

    /// The node curves around `γ` and the second parameter's stencil
    /// `(first, weights)`, combined: node `(k, sign·m)` (`sign` −1 for the
    /// slack nodes, 1 for pre-strain).
    fn blend(&self, gamma: f64, (m0, wm): (i64, [f64; 4]), sign: i64) -> Result<Vec<f64>, FitError> {
        let (k0, wk) = stencil(gamma, GAMMA_STEP);
        let mut y = vec![0.0; CORE_NODES];
        for (a, &wa) in wk.iter().enumerate() {
            for (b, &wb) in wm.iter().enumerate() {
                if wb == 0.0 {
                    continue;
                }
                let node = self.node(k0 + a as i64, sign * (m0 + b as i64))?;
                for (yi, ni) in y.iter_mut().zip(node.iter()) {
                    *yi += wa * wb * ni;
                }
            }
        }
        Ok(y)
    }

    /// Keeps `spline` under `key` (the cache is bounded) and hands it out.
    fn remember(&self, key: (u64, u64), spline: Spline) -> Rc<Spline> {
        let spline = Rc::new(spline);
        let mut cache = self.cache.borrow_mut();
        if cache.len() > 64 {
            cache.clear();
        }
        cache.insert(key, spline.clone());
        spline
    }

    /// The unit curve of a slack membrane that becomes taut at probe depth
    /// `onset` (mm): zero up to `onset`, then the tension-field curve
    /// ([`crate::mechanics::membrane::slack`]). The nodes are solved on the
    /// grid shifted by their own onset, `U_m(d_t,m + x)`, and interpolated
    /// (four points in γ and in `d_t`) at fixed distance `x` beyond the
    /// onset: the curves' kink at the onset then stays on a node instead of
    /// moving between them, and the shifted curves vary smoothly with `d_t`
    /// (the strain the probe adds beyond taut goes as `2 d_t x + x²`).
    /// `onset = 0` is the plain membrane.
    pub fn unit_slack(&self, gamma: f64, onset: f64) -> Result<Rc<Spline>, FitError> {
        if onset == 0.0 || self.bulk.is_some() {
            return self.unit(gamma, 1.0);
        }
        let key = (gamma.to_bits(), (-onset).to_bits());
        if let Some(s) = self.cache.borrow().get(&key) {
            return Ok(s.clone());
        }
        if !(gamma >= 0.0 && gamma.is_finite() && onset > 0.0 && onset.is_finite()) {
            return Err(FitError::NoConvergence(format!(
                "γ = {gamma}, slack onset {onset} mm outside the law's range"
            )));
        }
        let y = self.blend(gamma, stencil(onset, SLACK_STEP), -1)?;
        let x = self.grid.iter().map(|g| g + onset).collect();
        Ok(self.remember(key, Spline::natural(x, y)))
    }
}

/// `U` at depth `d`: zero where the probe is not pushing (`d ≤ 0`) or the
/// membrane is not yet taut (before a slack curve's first node).
pub fn at(u: &Spline, d: f64) -> f64 {
    value_and_slope(u, d).0
}

/// `U` and `dU/dd` at depth `d`, zero before the curve's first node.
fn value_and_slope(u: &Spline, d: f64) -> (f64, f64) {
    if d <= u.x[0].max(0.0) {
        (0.0, 0.0)
    } else {
        u.eval(d)
    }
}

/// The membrane's depth when the rig deflects: the measured depth is
/// `d = d_m + c (μ U(d_m) + k d_m)`; `d_m` solves it by safeguarded Newton (the left
/// side increases monotonically with `d_m`). `guess` (if in `(0, d)`)
/// starts the iteration: the previous sample's answer scaled to this depth
/// converges in a step or two where a start at `d` takes five or six.
pub fn membrane_depth(u: &Spline, mu: f64, k_plate: f64, c: f64, d: f64, guess: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, d);
    let mut x = if guess > 0.0 && guess < d { guess } else { d };
    for _ in 0..60 {
        let (f, df) = value_and_slope(u, x);
        let g = x + c * (mu * f + k_plate * x) - d;
        if g.abs() <= 1e-13 * d {
            break;
        }
        if g > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let mut next = x - g / (1.0 + c * (mu * df + k_plate));
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        x = next;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_stiffness_tends_to_the_point_load_plate() {
        let g = Geometry::new(1e-6, 20.0).unwrap();
        let k = plate_stiffness(1.0, g);
        let exact = 16.0 * PI / 400.0;
        assert!((k - exact).abs() < 1e-6 * exact, "{k} vs {exact}");
        // A rigid punch of finite size stiffens the plate.
        assert!(plate_stiffness(1.0, Geometry::SEED_RIG) > 16.0 * PI / 22.35f64.powi(2));
    }

    /// A bulk core's spline reproduces the bulk model between its nodes, for
    /// a sphere (whose d^1.5 start a spline follows worst) and a punch.
    #[test]
    fn a_bulk_core_follows_the_bulk_model() {
        use crate::mechanics::bulk::{self, Base, Indenter};
        for indenter in [Indenter::Sphere, Indenter::Punch] {
            let b = BulkGeometry { indenter, radius_mm: 1.5, thickness_mm: Some(6.0), base: Base::Bonded };
            let mut s = super::super::hypotheses::Samples::empty(Geometry::SEED_RIG, Some(b));
            s.depth = vec![0.0, 0.6];
            let core = ElasticCore::of(&s);
            let u = core.unit(0.0, 1.0).unwrap();
            let scale = bulk::force_per_modulus(&b, 0.6);
            let mut worst: f64 = 0.0;
            for k in 1..=600 {
                let d = 0.6 * f64::from(k) / 600.0;
                worst = worst.max((at(&u, d) - bulk::force_per_modulus(&b, d)).abs() / scale);
            }
            println!("{indenter:?}: largest spline error {worst:.1e} of the force at 0.6 mm");
            assert!(worst < 1e-4, "{indenter:?}: {worst}");
        }
    }

    /// Between nodes, the interpolated unit curve agrees with a direct solve
    /// at the same (γ, λ0) to 1e-5 of the force, near γ = 0 (one-sided
    /// stencil), at a large γ and with pre-strain. With the former γ step
    /// 0.125 it was 4.2e-5 off at γ = 0.04.
    #[test]
    fn interpolation_between_nodes_matches_a_direct_solve() {
        let core = ElasticCore::new(Geometry::SEED_RIG, 12.0);
        for (gamma, lambda0) in [(2.0371, 1.0), (0.04, 1.0), (3.3, 1.0213)] {
            let u = core.unit(gamma, lambda0).unwrap();
            let law = FungDemiray::new(1.0, gamma).unwrap();
            let depths = [3.0, 8.0, 12.0];
            let direct = if lambda0 == 1.0 {
                IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-10))
                    .unwrap()
                    .solve_curve(&depths)
                    .unwrap()
            } else {
                let pre = Prestretched::new(&law, lambda0).unwrap();
                IndentationSolver::new(&pre, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-10))
                    .unwrap()
                    .solve_curve(&depths)
                    .unwrap()
            };
            let scale = direct[2].force.abs();
            for (d, s) in depths.iter().zip(&direct) {
                let f = u.eval(*d).0;
                println!("γ {gamma} λ0 {lambda0} d {d}: {:.1e} of the force at 12 mm", (f - s.force).abs() / scale);
                assert!((f - s.force).abs() < 1e-5 * scale, "γ {gamma} λ0 {lambda0} d {d}: {f} vs {}", s.force);
            }
        }
    }

    /// A slack unit curve between nodes (in γ and in the onset depth) agrees
    /// with a direct tension-field solve to 1e-5 of the force, is zero up to
    /// its onset, and at onset 0 is the plain curve.
    #[test]
    fn slack_interpolation_matches_a_direct_solve() {
        let core = ElasticCore::new(Geometry::SEED_RIG, 12.0);
        for (gamma, onset) in [(2.0371, 1.37), (0.04, 0.11), (3.3, 4.61)] {
            let u = core.unit_slack(gamma, onset).unwrap();
            let law = FungDemiray::new(1.0, gamma).unwrap();
            let depths = [onset + 0.3, onset + 3.0, 8.0, 12.0];
            let direct = SlackIndentation::with_onset(&law, onset, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-10))
                .unwrap()
                .solve_curve(&depths)
                .unwrap();
            let scale = direct[3].force.abs();
            for (d, s) in depths.iter().zip(&direct) {
                let f = at(&u, *d);
                println!("γ {gamma} d_t {onset} d {d:.2}: {:.1e} of the force at 12 mm", (f - s.force).abs() / scale);
                assert!((f - s.force).abs() < 1e-5 * scale, "γ {gamma} d_t {onset} d {d}: {f} vs {}", s.force);
            }
            assert_eq!(at(&u, onset * 0.999), 0.0);
            assert_eq!(at(&u, 0.5 * onset), 0.0);
        }
        let plain = core.unit(2.0, 1.0).unwrap();
        let zero = core.unit_slack(2.0, 0.0).unwrap();
        assert_eq!(at(&plain, 7.3), at(&zero, 7.3));
    }

    #[test]
    fn spline_reproduces_a_cubic_inside_and_its_slope() {
        let x: Vec<f64> = (0..41).map(|i| i as f64 * 0.25).collect();
        let y: Vec<f64> = x.iter().map(|v| v * v * v).collect();
        let s = Spline::natural(x, y);
        let (f, df) = s.eval(5.1);
        assert!((f - 5.1f64.powi(3)).abs() < 1e-4 * 132.0, "{f}");
        assert!((df - 3.0 * 5.1 * 5.1).abs() < 1e-3 * 78.0, "{df}");
    }

    /// The evenly spaced grid's direct interval lookup finds the same
    /// interval as the binary search, at nodes, between them and beyond both
    /// ends; a grid that is not even falls back to the search.
    #[test]
    fn uniform_lookup_agrees_with_the_binary_search() {
        let x: Vec<f64> = (0..97).map(|i| 21.3 * i as f64 / 96.0).collect();
        let y: Vec<f64> = x.iter().map(|v| v.powf(2.7)).collect();
        let even = Spline::natural(x.clone(), y.clone());
        assert!(even.uniform.is_some());
        let mut searched = even.clone();
        searched.uniform = None;
        let probes = x.iter().copied().chain((-30..2200).map(|k| k as f64 * 0.01 + 1e-7)).chain([
            f64::MIN_POSITIVE,
            1e300,
            -1e300,
        ]);
        for t in probes {
            assert_eq!(even.interval(t), searched.interval(t), "t = {t}");
            let (a, b) = (even.eval(t), searched.eval(t));
            assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()), "t = {t}: {a:?} vs {b:?}");
        }
        let mut bent = x;
        bent[40] += 0.01;
        assert!(Spline::natural(bent, y).uniform.is_none());
    }

    /// The membrane depth behind a compliant rig solves its equation, from
    /// the plain start and from a warm one (near, far, useless), to the
    /// same root.
    #[test]
    fn membrane_depth_solves_the_compliance_equation_from_any_start() {
        let x: Vec<f64> = (0..97).map(|i| 20.0 * i as f64 / 96.0).collect();
        let y: Vec<f64> = x.iter().map(|v| 0.01 * v.powi(3) + 0.05 * v).collect();
        let u = Spline::natural(x, y);
        for (mu, c, d) in [(0.2, 0.5, 8.0), (1.0, 5.0, 15.0), (0.01, 0.0, 3.0), (2.0, 40.0, 0.5)] {
            let plain = membrane_depth(&u, mu, 0.1, c, d, f64::NAN);
            let (f, _) = u.eval(plain);
            assert!((plain + c * (mu * f + 0.1 * plain) - d).abs() <= 1e-12 * d, "μ {mu} c {c} d {d}: {plain}");
            for guess in [plain * 1.001, plain * 0.5, 1e-9, d * 0.999999, -1.0, f64::INFINITY] {
                let warm = membrane_depth(&u, mu, 0.1, c, d, guess);
                assert!((warm - plain).abs() <= 1e-11 * d, "guess {guess}: {warm} vs {plain}");
            }
        }
    }
}
