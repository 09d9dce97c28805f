//! Where a model and a recording disagree: phases of the protocol, cycles,
//! and regions of systematic residual beyond the noise. This module owns the
//! protocol segmentation (loading, hold, unloading from the displacement
//! history; cycles from the recording or inferred) and the mismatch locator
//! ([`systematic_regions`]); it sees residuals only and must not fit or
//! name a model.

use serde::Serialize;

/// One phase of the probe's motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    Loading,
    Hold,
    Unloading,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Loading => "loading",
            Phase::Hold => "hold",
            Phase::Unloading => "unloading",
        }
    }
}

/// Phase of every sample from the displacement history (in time order): the
/// sign of the central difference, with a tolerance for exact holds.
pub fn phases(depth: &[f64]) -> Vec<Phase> {
    let n = depth.len();
    let scale = depth.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
    let tol = 1e-9 * scale;
    (0..n)
        .map(|k| {
            let (a, b) = (depth[k.saturating_sub(1)], depth[(k + 1).min(n - 1)]);
            if b - a > tol {
                Phase::Loading
            } else if a - b > tol {
                Phase::Unloading
            } else {
                Phase::Hold
            }
        })
        .collect()
}

/// Cycle numbers (from 1) inferred from phases: a new cycle starts when
/// loading resumes after an unloading leg.
pub fn infer_cycles(phase: &[Phase]) -> Vec<u32> {
    let mut c = 1;
    let mut unloaded = false;
    phase
        .iter()
        .map(|p| {
            match p {
                Phase::Unloading => unloaded = true,
                Phase::Loading if unloaded => {
                    c += 1;
                    unloaded = false;
                }
                _ => {}
            }
            c
        })
        .collect()
}

/// A located systematic mismatch.
#[derive(Debug, Clone, Serialize)]
pub struct Region {
    /// `loading`, `hold` or `unloading`.
    pub phase: &'static str,
    pub from_mm: f64,
    pub to_mm: f64,
    pub from_s: f64,
    pub to_s: f64,
    pub cycle: u32,
    /// Mean of data − model over the region (N): positive where the
    /// recording lies above the model.
    #[serde(rename = "size_N")]
    pub size_n: f64,
    /// Recording index (0-based) among those analysed.
    pub recording: usize,
    /// `systematic` (residuals beyond noise) or `unphysical` (the model
    /// predicts the probe pulling on the membrane).
    pub kind: &'static str,
    pub samples: usize,
}

/// Block z-score above which a block mean is systematic: at 4σ a pure-noise
/// recording of 2,000 samples in blocks of 20 flags a block with probability
/// about 0.6 %.
pub const Z_BLOCK: f64 = 4.0;

/// Samples of one run: indices into the flat arrays.
pub struct Run<'a> {
    pub recording: usize,
    pub indices: &'a [usize],
}

/// Systematic regions of `residual` (data − model) with noise `sigma`.
/// `runs` lists sample indices of each (recording, cycle, phase) run.
///
/// Inside each run of one phase of one cycle the residuals
/// are averaged over blocks of `w` samples; a block whose mean exceeds
/// [`Z_BLOCK`] standard errors `σ/√w` is systematic, and neighbouring
/// systematic blocks of one sign merge into a region.
pub fn systematic_regions(
    runs: &[Run],
    residual: &[f64],
    depth: &[f64],
    time: &[f64],
    cycle: &[u32],
    phase: &[Phase],
    sigma: f64,
) -> Vec<Region> {
    let mut out = vec![];
    for run in runs {
        let idx = run.indices;
        if idx.is_empty() {
            continue;
        }
        let w = (idx.len() / 12).clamp(5, 50).min(idx.len());
        let blocks: Vec<&[usize]> = idx.chunks(w).filter(|b| b.len() * 2 >= w).collect();
        let mut current: Option<(Vec<usize>, f64)> = None;
        let mut flush = |cur: &mut Option<(Vec<usize>, f64)>| {
            if let Some((members, _)) = cur.take() {
                let mean = members.iter().map(|&i| residual[i]).sum::<f64>() / members.len() as f64;
                let (d0, d1) = minmax(members.iter().map(|&i| depth[i]));
                let (t0, t1) = minmax(members.iter().map(|&i| time[i]));
                out.push(Region {
                    phase: phase[members[0]].name(),
                    from_mm: d0,
                    to_mm: d1,
                    from_s: t0,
                    to_s: t1,
                    cycle: cycle[members[0]],
                    size_n: mean,
                    recording: run.recording,
                    kind: "systematic",
                    samples: members.len(),
                });
            }
        };
        for b in blocks {
            let mean = b.iter().map(|&i| residual[i]).sum::<f64>() / b.len() as f64;
            let z = mean * (b.len() as f64).sqrt() / sigma;
            if z.abs() > Z_BLOCK {
                let sign = z.signum();
                match &mut current {
                    Some((members, s)) if *s == sign => members.extend_from_slice(b),
                    _ => {
                        flush(&mut current);
                        current = Some((b.to_vec(), sign));
                    }
                }
            } else {
                flush(&mut current);
            }
        }
        flush(&mut current);
    }
    // Largest evidence first: |mean| √n.
    out.sort_by(|a, b| {
        (b.size_n.abs() * (b.samples as f64).sqrt()).total_cmp(&(a.size_n.abs() * (a.samples as f64).sqrt()))
    });
    out
}

fn minmax(it: impl Iterator<Item = f64>) -> (f64, f64) {
    it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_and_cycles_of_two_triangles_with_a_hold() {
        let d = [0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0];
        let p = phases(&d);
        assert_eq!(p[1], Phase::Loading);
        assert_eq!(p[3], Phase::Hold);
        assert_eq!(p[5], Phase::Unloading);
        let c = infer_cycles(&p);
        assert_eq!(c[1], 1);
        assert_eq!(c[8], 2);
    }

    #[test]
    fn a_step_in_the_residual_is_located_and_noise_is_not() {
        let n = 600;
        let idx: Vec<usize> = (0..n).collect();
        let depth: Vec<f64> = (0..n).map(|i| i as f64 * 0.02).collect();
        let time = depth.clone();
        // Deterministic ±σ alternation (pure noise) plus a 5σ bump on samples 300–399.
        let r: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 } + if (300..400).contains(&i) { 5.0 } else { 0.0 })
            .collect();
        let regions = systematic_regions(
            &[Run { recording: 0, indices: &idx }],
            &r,
            &depth,
            &time,
            &vec![1; n],
            &vec![Phase::Loading; n],
            1.0,
        );
        assert_eq!(regions.len(), 1, "{regions:?}");
        assert!((regions[0].from_mm - 6.0).abs() < 1.0 && (regions[0].to_mm - 8.0).abs() < 1.0);
        assert!((regions[0].size_n - 5.0).abs() < 0.5);
    }
}
