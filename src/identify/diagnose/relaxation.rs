//! Relaxation of the elastic force: Fung's quasi-linear viscoelasticity with a
//! Prony series of any number of terms, and a power-law (fractional)
//! relaxation written as a continuous spectrum of exponentials. This module
//! owns the relaxation functions and their exact recursive convolution for
//! piecewise-linear input; it sees forces and times only.

/// Quasi-linear viscoelasticity (Fung, *Biomechanics*, 2nd ed., §7.6):
/// `F(t) = ∫ G(t − s) dFe(s)` with `G = (1 − g) + g e^{−t/τ}` (normalised,
/// `G(0) = 1`), so `F = (1 − g)Fe + gH` with `H' = Fe' − H/τ`. For `Fe`
/// piecewise linear in time between samples the update of `H` over a step
/// `Δ` is exact: `H ← e^{−Δ/τ}H + (ΔFe/Δ) τ (1 − e^{−Δ/τ})`. The recording is
/// taken to start from rest (`H = Fe` at the first sample).
pub fn qlv_recursive(time: &[f64], fe: impl Iterator<Item = f64>, g: f64, tau: f64) -> Vec<f64> {
    let fe: Vec<f64> = fe.collect();
    qlv_prony(time, &fe, &[(g, tau)])
}

/// The same convolution for a Prony series `G = 1 − Σg_k + Σ g_k e^{−t/τ_k}`,
/// one history variable per term, all updated exactly per step.
///
/// The factors of a step, `e^{−Δ/τ}` and `τ(1 − e^{−Δ/τ})/Δ`, depend only on
/// `Δ`: they come from one `expm1` per term and are reused while the
/// interval repeats (uniformly sampled or binned recordings), so a step
/// usually costs a multiply-add per term instead of two exponentials — the
/// power-law spectrum's 29 terms made this the diagnosis's hot loop on
/// long recordings (issue 14).
pub fn qlv_prony(time: &[f64], fe: &[f64], terms: &[(f64, f64)]) -> Vec<f64> {
    let mut out = Vec::with_capacity(fe.len());
    let g_sum: f64 = terms.iter().map(|t| t.0).sum();
    let mut h: Vec<f64> = vec![fe.first().copied().unwrap_or(0.0); terms.len()];
    // (decay, φ) of each term for the interval `last_dt`.
    let mut factors: Vec<(f64, f64)> = vec![(1.0, 1.0); terms.len()];
    let mut last_dt = f64::NAN;
    for k in 0..fe.len() {
        if k > 0 {
            let dt = time[k] - time[k - 1];
            let df = fe[k] - fe[k - 1];
            if dt > 0.0 {
                if (dt - last_dt).abs() > 1e-12 * dt || last_dt.is_nan() {
                    last_dt = dt;
                    for (f, &(_, tau)) in factors.iter_mut().zip(terms) {
                        *f = step_factors(dt / tau);
                    }
                }
                for (hj, &(decay, phi)) in h.iter_mut().zip(&factors) {
                    *hj = decay * *hj + df * phi;
                }
            } else {
                for hj in h.iter_mut() {
                    *hj += df;
                }
            }
        }
        let hist: f64 = h.iter().zip(terms).map(|(hj, t)| t.0 * hj).sum();
        out.push((1.0 - g_sum) * fe[k] + hist);
    }
    out
}

/// `(e^{−x}, (1 − e^{−x})/x)` for `x = Δ/τ > 0`, from one `expm1` so that
/// neither cancels for small `x`.
fn step_factors(x: f64) -> (f64, f64) {
    if x < 1e-6 {
        return (1.0 - x + 0.5 * x * x, 1.0 - 0.5 * x);
    }
    let em = (-x).exp_m1();
    (1.0 + em, -em / x)
}

/// Nodes of the power-law spectrum.
const SPECTRUM_NODES: usize = 28;

/// A power-law relaxation `G(t) = 1 − g + g (1 + t/t0)^{−α}` as a Prony
/// series. The kernel is a Laplace transform,
/// `(1 + t/t0)^{−α} = Γ(α)^{−1} ∫₀^∞ x^{α−1} e^{−x} e^{−x t/t0} dx`, so it is a
/// continuous spectrum of exponentials with time constants `t0/x`; the
/// integral is taken by the trapezoidal rule in `ln x` over
/// `x ∈ [x_min, 40]` (`x_min` small enough to cover `t_max`), the mass
/// below `x_min` lumped into one long term, and the weights normalised so
/// that `G(0) = 1` exactly.
pub fn power_law_terms(g: f64, t0: f64, alpha: f64, t_max: f64) -> Vec<(f64, f64)> {
    let x_hi: f64 = 40.0;
    let x_lo = (0.02 * t0 / t_max.max(t0)).min(1e-2);
    let (a, b) = (x_lo.ln(), x_hi.ln());
    let h = (b - a) / (SPECTRUM_NODES - 1) as f64;
    let mut w: Vec<(f64, f64)> = (0..SPECTRUM_NODES)
        .map(|i| {
            let lx = a + h * i as f64;
            let x = lx.exp();
            let end = if i == 0 || i + 1 == SPECTRUM_NODES { 0.5 } else { 1.0 };
            (end * h * (alpha * lx - x).exp(), t0 / x)
        })
        .collect();
    // The mass below x_min, ∫₀^{x_min} x^{α−1}e^{−x}dx ≈ x_min^α/α, is one
    // long term (τ beyond 50 t_max: nearly constant over the recording).
    w.push((x_lo.powf(alpha) / alpha, 2.0 * t0 / x_lo));
    let total: f64 = w.iter().map(|t| t.0).sum();
    for t in &mut w {
        t.0 *= g / total;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact recursive update against a fine explicit integration of
    /// `H' = Fe' − H/τ` for a ramp–hold input.
    #[test]
    fn qlv_recursion_matches_the_ode() {
        let time: Vec<f64> = (0..=100).map(|k| k as f64 * 0.2).collect();
        let fe: Vec<f64> = time.iter().map(|&t| t.min(6.0) * 0.5).collect();
        let (g, tau) = (0.3, 2.5);
        let f = qlv_recursive(&time, fe.iter().copied(), g, tau);
        let (mut h, mut t) = (0.0, 0.0);
        let dt = 1e-4;
        let mut k = 1;
        while k < time.len() {
            let slope = if t < 6.0 { 0.5 } else { 0.0 };
            h += dt * (slope - h / tau);
            t += dt;
            if (t - time[k]).abs() < dt / 2.0 {
                let expect = (1.0 - g) * fe[k] + g * h;
                assert!((f[k] - expect).abs() < 1e-4, "t = {t}: {} vs {expect}", f[k]);
                k += 1;
            }
        }
        assert!((f[100] - 0.7 * 3.0).abs() < 0.3 * 3.0 * (-14.0f64 / 2.5).exp() + 1e-9);
    }

    /// The step factors agree with their direct formulas over the range of
    /// `Δ/τ`, and a recording whose interval changes gives the same forces
    /// as one computed step by step without reuse.
    #[test]
    fn step_factors_match_the_direct_formulas() {
        for x in [1e-9, 1e-7, 1e-6, 1e-4, 0.01, 0.5, 1.0, 7.0, 50.0, 800.0] {
            let (decay, phi) = step_factors(x);
            let (d0, p0) = ((-x).exp(), if x > 1e-3 { (1.0 - (-x).exp()) / x } else { 1.0 - x / 2.0 + x * x / 6.0 });
            // 1 + expm1 carries an absolute rounding error of ~1e-16 (the
            // history it multiplies is of the force's order).
            assert!((decay - d0).abs() <= 1e-14 * d0 + 4e-16, "x {x}: decay {decay} vs {d0}");
            assert!((phi - p0).abs() <= 1e-12 * p0, "x {x}: phi {phi} vs {p0}");
        }
        let time: Vec<f64> =
            (0..200).map(|k| if k < 100 { 0.1 * k as f64 } else { 10.0 + 0.37 * (k - 100) as f64 }).collect();
        let fe: Vec<f64> = time.iter().map(|t| (t * 0.3).min(2.0)).collect();
        let terms = [(0.2, 0.5), (0.1, 30.0)];
        let f = qlv_prony(&time, &fe, &terms);
        // Step by step with the factors recomputed at every sample.
        let mut h = [fe[0]; 2];
        for k in 1..time.len() {
            let dt = time[k] - time[k - 1];
            for (hj, (_, tau)) in h.iter_mut().zip(terms) {
                let x: f64 = dt / tau;
                *hj = (-x).exp() * *hj + (fe[k] - fe[k - 1]) * (1.0 - (-x).exp()) / x;
            }
            let want = 0.7 * fe[k] + 0.2 * h[0] + 0.1 * h[1];
            assert!((f[k] - want).abs() < 1e-12, "k {k}: {} vs {want}", f[k]);
        }
    }

    /// The spectrum reproduces the power law it discretises, from t = 0 to
    /// far beyond t0, and a step response is G itself.
    #[test]
    fn power_law_spectrum_reproduces_the_kernel() {
        for (t0, alpha) in [(0.5, 0.3), (2.0, 1.0), (10.0, 0.1)] {
            let terms = power_law_terms(1.0, t0, alpha, 1000.0);
            for t in [0.0, 0.1, 1.0, 10.0, 100.0, 1000.0] {
                let exact = (1.0 + t / t0).powf(-alpha);
                let approx: f64 = terms.iter().map(|(w, tau)| w * (-t / tau).exp()).sum();
                assert!((approx - exact).abs() < 5e-3, "t0 {t0} α {alpha} t {t}: {approx} vs {exact}");
            }
        }
        // A step in Fe at t = 0⁺ (one short ramp) relaxes as G.
        let time: Vec<f64> = (0..=2000).map(|k| k as f64 * 0.01).collect();
        let fe: Vec<f64> = time.iter().map(|&t| (t / 0.01).min(1.0)).collect();
        let terms = power_law_terms(0.4, 1.0, 0.5, 20.0);
        let f = qlv_prony(&time, &fe, &terms);
        let want = 0.6 + 0.4 * (1.0 + (20.0 - 0.005) / 1.0f64).powf(-0.5);
        assert!((f[2000] - want).abs() < 3e-3, "{} vs {want}", f[2000]);
    }
}
