//! Model-free estimate of the force noise of a recording. This module owns
//! the noise estimate the criteria are scaled by ([`estimate`]) and must never
//! look at a model.

use super::locate::Phase;

/// Robust noise standard deviation (N) of `force` sampled in the order given,
/// differencing only within runs of equal `phase` and equal `run` id (e.g.
/// recording index). `None` with fewer than 8 usable differences.
///
/// For a smooth signal sampled densely, the second
/// difference `Δ²f_k = f_{k+1} − 2f_k + f_{k−1}` is almost pure noise, with
/// variance `6σ²` for white noise of standard deviation `σ`. Differences are
/// taken only inside runs of one phase (a kink at a ramp→hold change is
/// signal, not noise), and the scale is the median absolute deviation
/// (`σ ≈ 1.4826 MAD/√6`), so the few differences that straddle a fast
/// transient cannot inflate it.
pub fn estimate(force: &[f64], phase: &[Phase], run: &[usize]) -> Option<f64> {
    let mut d2 = Vec::with_capacity(force.len());
    for k in 1..force.len().saturating_sub(1) {
        let same = |i: usize| phase[i] == phase[k] && run[i] == run[k];
        if same(k - 1) && same(k + 1) {
            d2.push(force[k + 1] - 2.0 * force[k] + force[k - 1]);
        }
    }
    if d2.len() < 8 {
        return None;
    }
    let med = median(&mut d2.clone());
    let mut dev: Vec<f64> = d2.iter().map(|v| (v - med).abs()).collect();
    Some(1.482_602_218_505_602 * median(&mut dev) / 6f64.sqrt())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A curved signal with a ramp→hold kink and white noise of 3 mN: the
    /// estimate is within 10 % of the truth.
    #[test]
    fn recovers_white_noise_on_a_curved_signal_with_a_kink() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.003).unwrap();
        let n = 2000;
        let mut f = vec![];
        let mut phase = vec![];
        for k in 0..n {
            let t = k as f64 / n as f64;
            let (signal, p) = if t < 0.5 {
                (3.0 * (2.0 * t).powi(3), Phase::Loading)
            } else {
                (3.0 - 0.4 * (1.0 - (-(t - 0.5) * 40.0).exp()), Phase::Hold)
            };
            f.push(signal + noise.sample(&mut rng));
            phase.push(p);
        }
        let s = estimate(&f, &phase, &vec![0; n]).unwrap();
        assert!((s - 0.003).abs() < 0.0003, "{s}");
    }
}
