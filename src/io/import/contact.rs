//! First contact: `--contact auto` estimates the force noise floor on the
//! approach (the samples before the force rises), finds the first
//! sustained rise above it, and shifts depth to the last sample still at
//! the floor; the shift's uncertainty is the larger distance from it to
//! the last sample at the baseline and to the first one clearly above the
//! floor. A threshold finds contact where the force has risen out of the
//! noise: for a slow rise (a sphere's d^1.5, a membrane's d³) true contact
//! may lie before it by the depth at which the force reaches the noise
//! floor; `keyhole diagnose`'s `displacement_offset` hypothesis measures
//! what is left. `--contact <mm>` shifts by a
//! given contact position; `none` leaves depth as exported.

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
/// end there and the estimate repeated, until it no longer moves.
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
    Some(ContactPoint {
        index: at_floor,
        shift_mm: displacement[at_floor],
        uncertainty_mm: bracket.iter().map(|b| (b - displacement[at_floor]).abs()).fold(0.0, f64::max),
        baseline_n: baseline,
        noise_n: noise,
        method: format!(
            "auto: noise floor {noise:.3e} N (robust s.d. from second differences of the first {len} samples, baseline {baseline:.3e} N); first sustained rise above baseline + 5 x floor at row {}; contact = last row at baseline + 1 x floor (row {})",
            first_above + 1,
            at_floor + 1
        ),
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

    #[test]
    fn flat_noise_has_no_contact() {
        let d: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let f: Vec<f64> = (0..100).map(|i| 1e-3 * ((i * 31 % 7) as f64)).collect();
        assert!(detect(&d, &f).is_none());
    }
}
