//! Long recordings binned for the diagnosis: a recording of more than
//! [`MAX_DIAGNOSIS_SAMPLES`] samples is analysed as the means of runs of `k`
//! consecutive samples (never across a change of recording, phase or
//! cycle), `k` the smallest that brings it within the limit. Every
//! hypothesis is fitted many times from several starts, so the diagnosis
//! costs about a millisecond per sample: 150,000 samples took 209 s, past
//! the 30 s every command must keep to (issue 14). The limit is 2,000, the
//! size of recording the diagnosis is specified for (issue 16): at 4,000 a
//! glitched 177,605-row ramp still took 28 s (the forward search has its
//! own budget besides, [`super::selection::SEARCH_BUDGET`]). The models are smooth on
//! the scale of a bin (a few thousandths of the test), so the means carry
//! the information of the samples they replace: a mean's noise is
//! `σ/√k`, with `σ` estimated from the full data before binning.

use super::hypotheses::Samples;
use super::locate::Phase;

/// Most samples the diagnosis fits (seconds of analysis).
pub const MAX_DIAGNOSIS_SAMPLES: usize = 2000;

/// `s` binned to at most about `max` means, with the bin length `k`; `None`
/// when it already fits. A bin ends early where a phase or cycle changes,
/// so the count can exceed `max` by the number of such changes; where the
/// phases flicker (a depth that is mostly noise changes direction every
/// few samples) and that leaves more than twice `max`, the bins run across
/// the changes and take the phase most of their samples have.
pub fn bin(s: &Samples, max: usize) -> Option<(Samples, usize)> {
    if s.len() <= max || max == 0 {
        return None;
    }
    let k = s.len().div_ceil(max);
    let within = bin_by(s, k, true);
    if within.len() <= 2 * max {
        return Some((within, k));
    }
    Some((bin_by(s, k, false), k))
}

/// Means of runs of at most `k` samples within each series, and within each
/// phase and cycle if `within_phases`.
fn bin_by(s: &Samples, k: usize, within_phases: bool) -> Samples {
    let mut out = Samples::empty(s.geometry, s.bulk);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    for r in &s.series {
        let start = out.len();
        let mut i = r.start;
        while i < r.end {
            let mut j = i + 1;
            while j < r.end && j - i < k && (!within_phases || (s.phase[j] == s.phase[i] && s.cycle[j] == s.cycle[i])) {
                j += 1;
            }
            out.depth.push(mean(&s.depth[i..j]));
            out.force.push(mean(&s.force[i..j]));
            out.time.push(mean(&s.time[i..j]));
            out.cycle.push(s.cycle[i]);
            out.phase.push(most_common(&s.phase[i..j]));
            i = j;
        }
        out.series.push(start..out.len());
    }
    // Means of a ramp lie on the same line: the rates are the full data's.
    out.rates = s.rates.clone();
    out
}

/// The phase most of `phases` have (the first on a tie).
fn most_common(phases: &[Phase]) -> Phase {
    let count = |p: Phase| phases.iter().filter(|&&q| q == p).count();
    let mut best = phases[0];
    for p in [Phase::Loading, Phase::Hold, Phase::Unloading] {
        if count(p) > count(best) {
            best = p;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::membrane::Geometry;

    fn samples(n: usize) -> Samples {
        let phase: Vec<Phase> = (0..n).map(|i| if i < n / 2 { Phase::Loading } else { Phase::Hold }).collect();
        Samples {
            geometry: Geometry::SEED_RIG,
            bulk: None,
            depth: (0..n).map(|i| i as f64).collect(),
            force: (0..n).map(|i| 2.0 * i as f64).collect(),
            time: (0..n).map(|i| 0.1 * i as f64).collect(),
            cycle: vec![1; n],
            phase,
            series: std::iter::once(0..n).collect(),
            rates: vec![None],
        }
    }

    /// Short recordings are left alone; a long one becomes means of `k`
    /// samples within each phase, whose values are the samples' means.
    #[test]
    fn bins_within_phases_to_the_limit() {
        assert!(bin(&samples(100), 100).is_none());
        let s = samples(1001);
        let (b, k) = bin(&s, 100).unwrap();
        assert_eq!(k, 11);
        // 500 loading samples → 46 bins (45 of 11, one of 5); 501 hold → 46 (45 of 11, one of 6).
        assert_eq!(b.len(), 92);
        assert_eq!(b.series, std::iter::once(0..92).collect::<Vec<_>>());
        assert_eq!(b.depth[0], 5.0);
        assert_eq!(b.force[0], 10.0);
        assert_eq!(b.phase[45], Phase::Loading);
        assert_eq!(b.depth[45], (495.0 + 499.0) / 2.0);
        assert_eq!(b.phase[46], Phase::Hold);
        assert_eq!(b.depth[46], 505.0);
        assert!((b.time[46] - 50.5).abs() < 1e-12);
        // Phases that flicker every sample still bin down to the limit.
        let mut s = samples(1000);
        for (i, p) in s.phase.iter_mut().enumerate() {
            *p = if i % 2 == 0 { Phase::Loading } else { Phase::Unloading };
        }
        s.phase[0] = Phase::Hold;
        let (b, k) = bin(&s, 100).unwrap();
        assert_eq!((k, b.len()), (10, 100));
        assert_eq!(b.depth[1], 14.5);
        assert_eq!(b.phase[0], Phase::Unloading, "5 unloading, 4 loading, 1 hold");
    }
}
