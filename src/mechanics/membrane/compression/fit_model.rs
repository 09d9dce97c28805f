//! Parallel-plate compression as a forward model of the fitter
//! ([`crate::identify::fit`]), and the conversion between a law's modulus
//! and the small-strain `Eh` of the capsule wall.

use super::{CompressionError, CompressionOptions, CompressionSolver, RestCapsule};
use crate::identify::fit::{CurveCache, FitError, ForwardModel};
use crate::math::linear_fit;
use crate::mechanics::material::{LawKind, MaterialError, MembraneLaw};
use nalgebra::DMatrix;

/// `Eh` of a law per unit of its modulus: the small-strain in-plane Young
/// modulus times thickness of an incompressible sheet, `Eh = (3/4) ∂t1/∂λ1`
/// at the identity (`∂t1/∂λ1 = 4Gh`, `E = 3G`). It is 3 for neo-Hookean and
/// Fung–Demiray and `3(1 + β)` for Mooney–Rivlin (`E = 6(C1 + C2)`).
pub fn young_thickness_per_modulus<L: MembraneLaw + ?Sized>(law: &L) -> Result<f64, MaterialError> {
    Ok(0.75 * law.tensions(1.0, 1.0)?.dt1_dl1 / law.modulus())
}

/// The law modulus `μ` (N/m) of a law kind with the given shape parameters
/// whose small-strain `Eh` equals `young_pa × thickness_m`.
pub fn modulus_for_young(kind: LawKind, shape: &[f64], young_pa: f64, thickness_m: f64) -> Result<f64, MaterialError> {
    for (name, value) in [("Young's modulus E (Pa)", young_pa), ("wall thickness h (m)", thickness_m)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(MaterialError::InvalidParameter { law: kind.id(), name, value, why: "must be finite and > 0" });
        }
    }
    let mut p = vec![1.0];
    p.extend_from_slice(shape);
    let unit = kind.build(&p)?;
    Ok(young_pa * thickness_m / young_thickness_per_modulus(&unit)?)
}

/// Parallel-plate compression as a forward model for [`crate::identify::fit`]:
/// `x` = dimensionless approach `α`, `y` = plate force (N).
///
/// Parameters θ, in order: the law modulus `μ` in N/m (`= 2C1h` for
/// Mooney–Rivlin and neo-Hookean; [`modulus_for_young`] converts from `E`
/// and `h`), then the law's shape parameters (`gamma` for Fung–Demiray,
/// `beta` for Mooney–Rivlin) unless they are fixed with
/// [`CompressionModel::fix_shape`] (Liu et al. fix `β = 0.1`), then an
/// optional force offset `offset_N` (default on: it absorbs a transducer
/// zero, as in [`crate::identify::fit::IndentationModel`]; a contact-point offset in
/// `α` would be the other natural nuisance parameter but makes the model
/// non-linear in it and is not provided). The force is linear in `μ`:
/// `F = μ r0 F̂(α; shape)`, so the `μ` and offset columns of the Jacobian
/// are exact and the robust start is a linear least-squares problem per
/// shape-grid value.
pub struct CompressionModel {
    pub law: LawKind,
    /// RestCapsule with its radius in metres.
    pub capsule: RestCapsule,
    pub options: CompressionOptions,
    fixed_shape: Option<Vec<f64>>,
    with_offset: bool,
    /// Last unit-modulus curve (`F/μ` in metres).
    cache: CurveCache,
}

impl CompressionModel {
    pub fn new(law: LawKind, capsule: RestCapsule, options: CompressionOptions) -> Self {
        Self { law, capsule, options, fixed_shape: None, with_offset: true, cache: CurveCache::default() }
    }

    /// Holds the shape parameters at the given values (not fitted).
    pub fn fix_shape(mut self, shape: &[f64]) -> Self {
        self.fixed_shape = Some(shape.to_vec());
        self
    }

    /// Whether a force offset is fitted (default true).
    pub fn with_offset(mut self, on: bool) -> Self {
        self.with_offset = on;
        self
    }

    fn n_shape_free(&self) -> usize {
        if self.fixed_shape.is_some() {
            0
        } else {
            self.law.shape_names().len()
        }
    }

    fn shape_of(&self, theta: &[f64]) -> Vec<f64> {
        match &self.fixed_shape {
            Some(s) => s.clone(),
            None => theta[1..1 + self.law.shape_names().len()].to_vec(),
        }
    }

    /// Force per unit modulus (m): `r0 F̂(α; shape)`.
    pub fn unit_curve(&self, shape: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        self.cache.get_or_solve(shape, x, || {
            let mut p = vec![1.0];
            p.extend_from_slice(shape);
            let law = self.law.build(&p)?;
            let solver = CompressionSolver::new(&law, self.capsule, self.options).map_err(to_fit)?;
            let r0 = self.capsule.radius;
            Ok(solver.solve_curve(x).map_err(to_fit)?.iter().map(|s| s.force * r0).collect())
        })
    }

    fn shape_grid(&self) -> Vec<Vec<f64>> {
        if let Some(s) = &self.fixed_shape {
            return vec![s.clone()];
        }
        match self.law {
            LawKind::FungDemiray => [0.0, 0.5, 1.0, 2.0, 4.0].iter().map(|&g| vec![g]).collect(),
            LawKind::MooneyRivlin => [0.0, 0.1, 0.3, 1.0].iter().map(|&b| vec![b]).collect(),
            LawKind::NeoHookean => vec![vec![]],
        }
    }
}

fn to_fit(e: CompressionError) -> FitError {
    FitError::NoConvergence(format!("compression forward model: {e}"))
}

impl ForwardModel for CompressionModel {
    fn param_names(&self) -> Vec<String> {
        let mut v = vec!["mu_N_per_m".to_string()];
        if self.fixed_shape.is_none() {
            v.extend(self.law.shape_names().iter().map(|s| s.to_string()));
        }
        if self.with_offset {
            v.push("offset_N".into());
        }
        v
    }

    fn predict(&self, theta: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        let f = self.unit_curve(&self.shape_of(theta), x)?;
        let off = if self.with_offset { theta[1 + self.n_shape_free()] } else { 0.0 };
        Ok(f.iter().map(|fi| theta[0] * fi + off).collect())
    }

    /// Exact columns for `μ` and the offset; shape columns by central
    /// differences (one-sided at a bound), step `10⁻⁴` of the value.
    fn jacobian(&self, theta: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError> {
        let ns = self.n_shape_free();
        let shape = self.shape_of(theta);
        let base = self.unit_curve(&shape, x)?;
        let mut j = DMatrix::zeros(x.len(), theta.len());
        for (i, &b) in base.iter().enumerate() {
            j[(i, 0)] = b;
            if self.with_offset {
                j[(i, 1 + ns)] = 1.0;
            }
        }
        for k in 0..ns {
            let h = 1e-4 * shape[k].abs().max(0.05);
            let (mut sp, mut sm) = (shape.clone(), shape.clone());
            sp[k] += h;
            sm[k] -= h;
            let (lo, step) = if sm[k] < 0.0 { (shape.clone(), h) } else { (sm, 2.0 * h) };
            let fp = self.unit_curve(&sp, x)?;
            let fm = self.unit_curve(&lo, x)?;
            for i in 0..x.len() {
                j[(i, 1 + k)] = theta[0] * (fp[i] - fm[i]) / step;
            }
        }
        self.unit_curve(&shape, x)?;
        Ok(j)
    }

    fn starts(&self, x: &[f64], y: &[f64]) -> Result<Vec<Vec<f64>>, FitError> {
        let mut scored = vec![];
        for shape in self.shape_grid() {
            let Ok(f) = self.unit_curve(&shape, x) else { continue };
            // Least squares `y ≈ μ f + offset`, or `y ≈ μ f` through the origin.
            let (mu, off, ssr) = if self.with_offset {
                let Some(line) = linear_fit(&f, y) else { continue };
                line
            } else {
                let sff: f64 = f.iter().map(|v| v * v).sum();
                let mu = f.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / sff;
                (mu, 0.0, f.iter().zip(y).map(|(a, b)| (mu * a - b).powi(2)).sum())
            };
            if mu.is_nan() || mu <= 0.0 {
                continue;
            }
            let mut t = vec![mu];
            if self.fixed_shape.is_none() {
                t.extend(shape);
            }
            if self.with_offset {
                t.push(off);
            }
            scored.push((ssr, t));
        }
        if scored.is_empty() {
            return Err(FitError::NoConvergence("no starting point for the compression model".into()));
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(scored.into_iter().map(|(_, t)| t).collect())
    }

    fn project(&self, theta: &mut [f64]) {
        theta[0] = theta[0].max(1e-12);
        if self.fixed_shape.is_none() {
            for (k, (lo, hi)) in self.law.shape_ranges().iter().enumerate() {
                theta[1 + k] = theta[1 + k].clamp(*lo, 4.0 * hi);
            }
        }
    }
}
