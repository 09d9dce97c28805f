//! Rate dependence across recordings of one sample: each recording's ramp
//! rate (the depth/time slope of its moving samples) and the power-law
//! rate sensitivity of the apparent modulus, `μ_eff = μ (v/v_ref)^m`, with
//! the first recording's rate as `v_ref`. This module owns the rate
//! estimate and the scale factor; [`super::compose`] applies it to the
//! elastic force of each recording.
//!
//! **The model.** A power law in the rate is the ramp-only limit of
//! power-law (fractional) viscoelasticity: with a relaxation modulus
//! `G(t) ∝ t^(−m)` (Nutting 1921, J. Franklin Inst. 191:679–685; Lakes 2009,
//! *Viscoelastic Materials*, Cambridge, ch. 2), a ramp at constant rate `v`
//! gives a force at depth `d` that scales as `v^m` at fixed `d`, so the
//! apparent modulus of a ramp is `μ (v/v_ref)^m`. Soft tissues show such
//! stiffening with loading rate with small exponents (brain tissue: Miller
//! & Chinzei 1997, J. Biomech. 30:1115–1121). One ramp cannot reveal it —
//! `(v/v_ref)^m` is a constant that the modulus absorbs — but two
//! recordings of the same sample at different rates can. `m` is bounded
//! below by 0 (a physical bound: no rate dependence); a second recording
//! that is *softer* although faster points to preconditioning or damage
//! between the recordings, not to a negative exponent.

use super::locate::Phase;

/// Rates (mm/s) of two recordings must differ by at least this ratio for
/// `rate_dependence` to be tried: closer rates cannot separate `m` from μ.
pub const MIN_RATE_RATIO: f64 = 1.25;

/// The ramp rate (mm/s) of one recording: the median of `|Δd/Δt|` over
/// consecutive samples that move within one loading or unloading phase.
/// `None` when the recording has no time axis (`timed` false) or no moving
/// samples.
pub fn ramp_rate(depth: &[f64], time: &[f64], phase: &[Phase], timed: bool) -> Option<f64> {
    if !timed {
        return None;
    }
    let mut v: Vec<f64> = (1..depth.len())
        .filter(|&i| phase[i] == phase[i - 1] && phase[i] != Phase::Hold)
        .filter_map(|i| {
            let (dd, dt) = (depth[i] - depth[i - 1], time[i] - time[i - 1]);
            (dt > 0.0 && dd != 0.0).then(|| (dd / dt).abs())
        })
        .filter(|r| r.is_finite())
        .collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

/// Why the rates of these recordings cannot show rate dependence (`None`
/// when they can): one recording, one without a time axis, or rates too close.
pub fn not_applicable(rates: &[Option<f64>]) -> Option<String> {
    const WHAT: &str = "rate_dependence is not tried:";
    if rates.len() < 2 {
        return Some(format!(
            "{WHAT} one recording cannot separate a rate-dependent modulus from the modulus itself; give a second recording of the same sample at another ramp rate (keyhole diagnose A.csv B.csv)"
        ));
    }
    if let Some(i) = rates.iter().position(|r| r.is_none()) {
        return Some(format!(
            "{WHAT} recording {} has no time column and no rate_mm_per_s, so its ramp rate is unknown",
            i + 1
        ));
    }
    let known: Vec<f64> = rates.iter().flatten().copied().collect();
    let (lo, hi) = known.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    // Rates are finite and positive (see `ramp_rate`).
    if hi < MIN_RATE_RATIO * lo {
        return Some(format!(
            "{WHAT} the recordings' ramp rates ({}) differ by less than {MIN_RATE_RATIO}×, too little to separate the rate exponent from the modulus",
            known.iter().map(|r| format!("{r:.4} mm/s")).collect::<Vec<_>>().join(", ")
        ));
    }
    None
}

/// Modulus factor of each recording, `(v_i/v_1)^m` (1 where a rate is unknown).
pub fn factors(rates: &[Option<f64>], m: f64) -> Vec<f64> {
    let reference = rates.first().copied().flatten();
    rates
        .iter()
        .map(|r| match (r, reference) {
            (Some(v), Some(v0)) if *v > 0.0 && v0 > 0.0 => (v / v0).powf(m),
            _ => 1.0,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_of_a_triangle_is_its_slope_and_holds_do_not_count() {
        let time: Vec<f64> = (0..=40).map(|k| k as f64 * 0.5).collect();
        let depth: Vec<f64> = time
            .iter()
            .map(|&t| {
                if t <= 5.0 {
                    2.0 * t
                } else if t <= 15.0 {
                    10.0
                } else {
                    10.0 - 2.0 * (t - 15.0)
                }
            })
            .collect();
        let phase = super::super::locate::phases(&depth);
        let r = ramp_rate(&depth, &time, &phase, true).unwrap();
        assert!((r - 2.0).abs() < 1e-12, "{r}");
        assert_eq!(ramp_rate(&depth, &time, &phase, false), None);
    }

    #[test]
    fn factors_are_relative_to_the_first_recording() {
        let f = factors(&[Some(1.0), Some(10.0)], 0.1);
        assert_eq!(f[0], 1.0);
        assert!((f[1] - 10f64.powf(0.1)).abs() < 1e-15);
        assert!(not_applicable(&[Some(1.0)]).unwrap().contains("one recording"));
        assert!(not_applicable(&[Some(1.0), None]).unwrap().contains("recording 2"));
        assert!(not_applicable(&[Some(1.0), Some(1.1)]).unwrap().contains("differ by less"));
        assert!(not_applicable(&[Some(1.0), Some(8.0)]).is_none());
    }
}
