//! First contact: `--contact auto` estimates the force noise floor on the
//! approach (the samples before the force rises), finds the first
//! sustained rise above it, then refines that threshold contact by fitting
//! the onset of the rise. A threshold alone finds contact where the force
//! has risen out of the noise: for a slow rise (a sphere's d^1.5, a
//! membrane's d³) true contact lies before it by the depth at which the
//! force reaches the noise floor — 0.1–0.25 mm on the vendor fixtures. The
//! onset is fitted with `F = b + k (d − d0)₊^p`, `p ∈ [1, 3.5]` free (punch 1,
//! sphere 1.5, cone 2, clamped membrane 3), contact `d0` and its
//! uncertainty from the profile of the residual over `d0` (Δχ² = 1), as
//! indentation practice fits the contact point with the model (Crick & Yin
//! 2007, *J. Biomech. Eng.* 129; Lin, Dimitriadis & Horkay 2007, *J.
//! Biomech. Eng.* 129). Where the onset is not a power law within the
//! noise (adhesion, a drifting approach, a step), the threshold contact is
//! kept and the method says why; `keyhole diagnose`'s `displacement_offset`
//! hypothesis measures what is left. `--contact <mm>` shifts by a given
//! contact position; `none` leaves depth as exported.

/// `--contact`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Contact {
    #[default]
    Auto,
    None,
    /// Contact at this displacement (mm, after unit conversion and sign).
    At(f64),
}

impl Contact {
    /// `auto`, `none` or a number of millimetres.
    pub fn parse(text: &str) -> Result<Contact, String> {
        match text.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Contact::Auto),
            "none" => Ok(Contact::None),
            t => match t.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Contact::At(v)),
                _ => Err(format!("--contact `{text}`: expected auto, none or a contact position in mm")),
            },
        }
    }
}

/// The contact found (or given) and what follows from it.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPoint {
    /// Row index of the contact (rows before it are the approach).
    pub index: usize,
    /// Displacement at contact (mm), subtracted from every row.
    pub shift_mm: f64,
    /// Uncertainty of the shift (mm).
    pub uncertainty_mm: f64,
    /// Force baseline on the approach (N), subtracted from every row (auto only).
    pub baseline_n: f64,
    /// Noise floor, a robust standard deviation of the approach force (N).
    pub noise_n: f64,
    pub method: String,
}

/// Finds first contact in a loading curve whose force and depth are
/// already positive in loading. `None` when there is no rise above the noise.
///
/// The approach window starts as the first 40 % of the samples before the
/// force first reaches 10 % of its rise; the baseline (median) and noise
/// (from second differences, blind to a drift) are estimated on it; the
/// first sustained rise above baseline + 5 noise is found from the start;
/// if the contact so found lies inside the window, the window is cut to
/// end there and the estimate repeated, until it no longer moves. The
/// threshold contact is then refined by [`fit_onset`] (module doc).
pub fn detect(displacement: &[f64], force: &[f64]) -> Option<ContactPoint> {
    let n = force.len();
    let peak = (0..n).max_by(|&a, &b| force[a].total_cmp(&force[b]))?;
    if peak < 4 {
        return None;
    }
    let start_level = median(&force[..5.min(peak)]);
    let rise = force[peak] - start_level;
    let i10 = (0..=peak).find(|&i| force[i] - start_level > 0.1 * rise).unwrap_or(peak);
    let mut len = ((0.4 * i10 as f64).ceil() as usize).max(5).min(peak);
    let mut found = None;
    for _ in 0..30 {
        let window = &force[..len];
        let baseline = median(window);
        // Noise from second differences: for white noise of s.d. σ they
        // have s.d. σ√6; a linear drift does not enter.
        let second: Vec<f64> = window.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
        let mad = if second.is_empty() { 0.0 } else { median(&second.iter().map(|v| v.abs()).collect::<Vec<_>>()) };
        // A quantised load cell can give 0: fall back to its resolution.
        let resolution = smallest_step(window).unwrap_or(0.0);
        let noise = (1.4826 * mad / 6f64.sqrt()).max(resolution).max(1e-9 * rise.abs());
        let threshold = baseline + 5.0 * noise;
        if force[peak] <= threshold {
            return None;
        }
        let sustain = (peak / 50).clamp(3, 20);
        let first_above = (0..=peak).find(|&i| (i..(i + sustain).min(peak + 1)).all(|j| force[j] > threshold))?;
        let at_floor = (0..first_above).rev().find(|&i| force[i] <= baseline + noise).unwrap_or(0);
        let at_baseline = (0..=at_floor).rev().find(|&i| force[i] <= baseline).unwrap_or(0);
        found = Some((at_floor, at_baseline, first_above, baseline, noise, len));
        let next = (at_floor + 1).max(5).min(len);
        if next >= len {
            break;
        }
        len = next;
    }
    let (at_floor, at_baseline, first_above, baseline, noise, len) = found?;
    let bracket = [displacement[at_baseline], displacement[first_above]];
    let threshold_method = format!(
        "auto: noise floor {noise:.3e} N (robust s.d. from second differences of the first {len} samples, baseline {baseline:.3e} N); first sustained rise above baseline + 5 x floor at row {}; threshold contact = last row at baseline + 1 x floor (row {})",
        first_above + 1,
        at_floor + 1
    );
    let threshold = ContactPoint {
        index: at_floor,
        shift_mm: displacement[at_floor],
        uncertainty_mm: bracket.iter().map(|b| (b - displacement[at_floor]).abs()).fold(0.0, f64::max),
        baseline_n: baseline,
        noise_n: noise,
        method: threshold_method.clone(),
    };
    match fit_onset(displacement, force, baseline, noise, first_above, peak) {
        Ok(onset) => {
            // Contact snapped to the row nearest the fitted d0 (rows before
            // it are the approach; the snap is inside the uncertainty).
            let index = (0..=first_above)
                .min_by(|&a, &b| (displacement[a] - onset.d0).abs().total_cmp(&(displacement[b] - onset.d0).abs()))
                .unwrap_or(first_above);
            let shift = displacement[index];
            Some(ContactPoint {
                index,
                shift_mm: shift,
                uncertainty_mm: onset.uncertainty.max((shift - onset.d0).abs()),
                baseline_n: baseline,
                noise_n: noise,
                method: format!(
                    "{threshold_method}; refined by fitting F = b + k (d - d0)^p to the onset (rows {}-{}, p = {:.2}, residual {:.2} x floor): d0 = {:.6} mm ± {:.2e} mm (profile, Δχ² = 1), contact row {}",
                    onset.rows.0 + 1,
                    onset.rows.1 + 1,
                    onset.power,
                    onset.residual_over_noise,
                    onset.d0,
                    onset.uncertainty,
                    index + 1
                ),
            })
        }
        Err(why) => Some(ContactPoint { method: format!("{threshold_method}; not refined: {why}"), ..threshold }),
    }
}

/// The onset fit of [`fit_onset`].
#[derive(Debug, Clone, PartialEq)]
pub struct Onset {
    /// Contact (mm).
    pub d0: f64,
    /// Half-width of the `d0` interval within Δχ² = 1 of the best (mm).
    pub uncertainty: f64,
    pub power: f64,
    /// Root-mean-square residual over the noise floor.
    pub residual_over_noise: f64,
    /// First and last row fitted.
    pub rows: (usize, usize),
}

/// Fits `F − baseline = b + k (d − d0)₊^p` to the onset of the rise: the rows
/// from well before the threshold contact (`first_above`) up to where the
/// force reaches a fifth of its rise, at most 400 of them. `d0` runs over a
/// grid (refined around its best), `p` over `[1, 3.5]` in steps of 0.05,
/// `k` and the level before contact by linear least squares. Refused — the caller keeps the threshold —
/// when the onset has too few rows, the best `d0` sits on the edge of its
/// range, or the fit misses by more than 3× the noise floor (the rise is
/// not a power-law onset).
pub fn fit_onset(
    displacement: &[f64],
    force: &[f64],
    baseline: f64,
    noise: f64,
    first_above: usize,
    peak: usize,
) -> Result<Onset, String> {
    let rise = force[peak] - baseline;
    let top = (first_above..=peak).find(|&i| force[i] - baseline >= 0.2 * rise).unwrap_or(peak);
    let (d_first, d_top) = (displacement[first_above], displacement[top]);
    let span = d_top - d_first;
    if span.is_nan() || span <= 0.0 {
        return Err("the rise is too abrupt to fit (a fifth of the force within one row)".into());
    }
    // Reach back twice the onset's length into the approach (true contact
    // lies before the threshold by less than the onset's length for p ≤ 3.5).
    let from = (0..=first_above).find(|&i| displacement[i] >= d_first - 2.0 * span).unwrap_or(0);
    let rows: Vec<usize> = if top - from + 1 > 400 {
        (0..400).map(|k| from + k * (top - from) / 399).collect()
    } else {
        (from..=top).collect()
    };
    let n_rise = rows.iter().filter(|&&i| i >= first_above).count();
    if rows.len() < 12 || n_rise < 6 {
        return Err(format!("{} onset rows ({n_rise} in the rise): too few to fit", rows.len()));
    }
    let x: Vec<f64> = rows.iter().map(|&i| displacement[i]).collect();
    let y: Vec<f64> = rows.iter().map(|&i| force[i] - baseline).collect();
    let m = y.len() as f64;
    let (sy, yy): (f64, f64) = (y.iter().sum(), y.iter().map(|v| v * v).sum());
    // Residual sum of squares at (d0, p), with the level `b` before contact
    // and `k ≥ 0` by linear least squares: a baseline estimated apart would
    // bias a slow onset's d0 by (δb/k)^(1/p) — 0.02 mm for 20 µN on a
    // sphere of k = 0.01 N/mm^1.5.
    let rss = |d0: f64, p: f64| {
        let (mut sb, mut bb, mut by) = (0.0, 0.0, 0.0);
        for (xi, yi) in x.iter().zip(&y) {
            if *xi > d0 {
                let b = (xi - d0).powf(p);
                sb += b;
                bb += b * b;
                by += b * yi;
            }
        }
        let det = m * bb - sb * sb;
        let flat = yy - sy * sy / m;
        if det.is_nan() || det <= 0.0 {
            return flat;
        }
        let k = (m * by - sb * sy) / det;
        if k <= 0.0 {
            return flat;
        }
        let b0 = (sy - k * sb) / m;
        // Σ(y − b0 − k b)² expanded.
        (yy - 2.0 * b0 * sy - 2.0 * k * by + m * b0 * b0 + 2.0 * b0 * k * sb + k * k * bb).max(0.0)
    };
    let powers: Vec<f64> = (0..=50).map(|k| 1.0 + 0.05 * k as f64).collect();
    let best_at = |d0: f64| powers.iter().map(|&p| (rss(d0, p), p)).min_by(|a, b| a.0.total_cmp(&b.0)).expect("powers");
    let (lo, hi) = (x[0], d_first);
    let coarse = 120;
    let h = (hi - lo) / coarse as f64;
    let profile: Vec<(f64, f64, f64)> = (0..=coarse)
        .map(|k| {
            let d0 = lo + h * k as f64;
            let (r, p) = best_at(d0);
            (d0, r, p)
        })
        .collect();
    let (k_best, _) =
        profile.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(k, v)| (k, *v)).expect("profile");
    if k_best == 0 {
        return Err(
            "the best contact lies at the start of the fitted approach (the approach itself rises: drift or adhesion?)"
                .into(),
        );
    }
    // Refine around the best coarse node.
    let fine: Vec<(f64, f64, f64)> = (0..=40)
        .map(|k| {
            let d0 = profile[k_best].0 + h * (k as f64 / 20.0 - 1.0);
            let (r, p) = best_at(d0);
            (d0, r, p)
        })
        .collect();
    let &(d0, r_min, power) = fine.iter().min_by(|a, b| a.1.total_cmp(&b.1)).expect("fine");
    let dof = (rows.len() - 4) as f64;
    let residual_over_noise = (r_min / dof).sqrt() / noise;
    if residual_over_noise.is_nan() || residual_over_noise > 3.0 {
        return Err(format!(
            "the onset is not a power law within the noise (residual {residual_over_noise:.1} x floor)"
        ));
    }
    // Δχ² = 1 with the noise (or the fit's own scatter, if larger).
    let s2 = noise.powi(2).max(r_min / dof);
    let within = |v: &(f64, f64, f64)| v.1 <= r_min + s2;
    let grid = profile.iter().chain(&fine).filter(|v| within(v));
    let (a, b) = grid.fold((d0, d0), |(a, b), v| (a.min(v.0), b.max(v.0)));
    // No contact is known better than the rows resolve it: one row's
    // spacing at the threshold is the floor of the uncertainty.
    let spacing = (displacement[first_above] - displacement[first_above.saturating_sub(1)]).abs();
    Ok(Onset {
        d0,
        uncertainty: (d0 - a).max(b - d0).max(h / 20.0).max(spacing),
        power,
        residual_over_noise,
        rows: (rows[0], top),
    })
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len().is_multiple_of(2) {
        0.5 * (v[m - 1] + v[m])
    } else {
        v[m]
    }
}

/// The smallest non-zero difference between values (a quantisation step).
fn smallest_step(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Hertz-like curve after a flat noisy approach: contact at d = 2.
    fn curve(noise: f64) -> (Vec<f64>, Vec<f64>) {
        let d: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let f = d
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let wiggle = noise * (((i * 7919) % 13) as f64 / 6.0 - 1.0);
                0.05 + wiggle + if x > 2.0 { 0.3 * (x - 2.0_f64).powf(1.5) } else { 0.0 }
            })
            .collect();
        (d, f)
    }

    #[test]
    fn contact_is_found_within_its_stated_uncertainty() {
        let (d, f) = curve(1e-4);
        let c = detect(&d, &f).expect("contact");
        assert!((c.shift_mm - 2.0).abs() <= c.uncertainty_mm + 0.011, "{c:?}");
        assert!(c.uncertainty_mm < 0.2, "{c:?}");
        assert!((c.baseline_n - 0.05).abs() < 1e-3);
    }

    /// Deterministic, white-looking noise of standard deviation `sd`
    /// (uniform: half-width `sd √3`).
    fn hashed_noise(i: usize, sd: f64) -> f64 {
        let u = ((i as f64 * 12.9898 + 0.5).sin() * 43_758.545_3).fract();
        sd * 3f64.sqrt() * u
    }

    /// A sphere's d^1.5 and a membrane's d³ (contact at 2 mm, 0.5 mN of
    /// noise): the threshold is late by about
    /// 0.1 and 0.25 mm; the fitted onset finds contact within its stated
    /// uncertainty, and that uncertainty is honest (a few hundredths).
    #[test]
    fn slow_rises_are_refined_to_their_true_contact() {
        for (p, k, late) in [(1.5, 0.01, 0.05), (3.0, 0.02, 0.1)] {
            let d: Vec<f64> = (0..600).map(|i| i as f64 * 0.01).collect();
            let f: Vec<f64> = d
                .iter()
                .enumerate()
                .map(|(i, &x)| 0.05 + hashed_noise(i, 5e-4) + if x > 2.0 { k * (x - 2.0_f64).powf(p) } else { 0.0 })
                .collect();
            let c = detect(&d, &f).expect("contact");
            assert!(c.method.contains("refined"), "{}", c.method);
            assert!((c.shift_mm - 2.0).abs() <= c.uncertainty_mm + 1e-9, "p {p}: {c:?}");
            assert!((c.shift_mm - 2.0).abs() < 0.04 && c.uncertainty_mm < 0.08, "p {p}: {c:?}");
            // The threshold alone (what the method names first) was late.
            let row: usize = c
                .method
                .split("threshold contact = last row at baseline + 1 x floor (row ")
                .nth(1)
                .unwrap()
                .split(')')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            assert!(d[row - 1] - 2.0 > late, "p {p}: threshold at {}", d[row - 1]);
        }
    }

    /// An approach whose force creeps up before contact (a drifting load
    /// cell) is no power-law onset from a flat baseline: the threshold
    /// contact is kept and the method says why.
    #[test]
    fn an_onset_that_is_no_power_law_keeps_the_threshold() {
        let d: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        // A step of 0.2 N at 2 mm: no power law fits a jump within the noise.
        let f: Vec<f64> = d
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                0.05 + 1e-4 * (((i * 7919) % 13) as f64 / 6.0 - 1.0)
                    + if x > 2.0 { 0.2 + 0.01 * (x - 2.0) } else { 0.0 }
            })
            .collect();
        let c = detect(&d, &f).expect("contact");
        assert!(c.method.contains("not refined"), "{}", c.method);
        assert!((c.shift_mm - 2.0).abs() < 0.03, "{c:?}");
    }

    #[test]
    fn flat_noise_has_no_contact() {
        let d: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let f: Vec<f64> = (0..100).map(|i| 1e-3 * ((i * 31 % 7) as f64)).collect();
        assert!(detect(&d, &f).is_none());
    }
}
