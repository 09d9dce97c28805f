//! Long recordings binned for the diagnosis: a recording of more than
//! [`MAX_DIAGNOSIS_SAMPLES`] samples is analysed as the means of runs of `k`
//! consecutive samples (never across a change of recording, phase or
//! cycle), `k` the smallest that brings it within the limit. Every
//! hypothesis is fitted many times from several starts, so the diagnosis
//! costs about a millisecond per sample: 150,000 samples took 209 s, past
//! the 30 s every command must keep to (issue 14). The models are smooth on
//! the scale of a bin (a few thousandths of the test), so the means carry
//! the information of the samples they replace: a mean's noise is
//! `σ/√k`, with `σ` estimated from the full data before binning.

use super::hypotheses::Samples;

/// Most samples the diagnosis fits (a few seconds of analysis).
pub const MAX_DIAGNOSIS_SAMPLES: usize = 4000;

/// `s` binned to at most about `max` means, with the bin length `k`; `None`
/// when it already fits (a bin ends early where a phase or cycle changes,
/// so the count can exceed `max` by the number of such changes).
pub fn bin(s: &Samples, max: usize) -> Option<(Samples, usize)> {
    if s.len() <= max || max == 0 {
        return None;
    }
    let k = s.len().div_ceil(max);
    let mut out = Samples {
        geometry: s.geometry,
        depth: vec![],
        force: vec![],
        time: vec![],
        cycle: vec![],
        phase: vec![],
        series: vec![],
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    for r in &s.series {
        let start = out.len();
        let mut i = r.start;
        while i < r.end {
            let mut j = i + 1;
            while j < r.end && j - i < k && s.phase[j] == s.phase[i] && s.cycle[j] == s.cycle[i] {
                j += 1;
            }
            out.depth.push(mean(&s.depth[i..j]));
            out.force.push(mean(&s.force[i..j]));
            out.time.push(mean(&s.time[i..j]));
            out.cycle.push(s.cycle[i]);
            out.phase.push(s.phase[i]);
            i = j;
        }
        out.series.push(start..out.len());
    }
    Some((out, k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::diagnose::locate::Phase;
    use crate::mechanics::membrane::Geometry;

    fn samples(n: usize) -> Samples {
        let phase: Vec<Phase> = (0..n).map(|i| if i < n / 2 { Phase::Loading } else { Phase::Hold }).collect();
        Samples {
            geometry: Geometry::SEED_RIG,
            depth: (0..n).map(|i| i as f64).collect(),
            force: (0..n).map(|i| 2.0 * i as f64).collect(),
            time: (0..n).map(|i| 0.1 * i as f64).collect(),
            cycle: vec![1; n],
            phase,
            series: vec![0..n],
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
        assert_eq!(b.series, vec![0..92]);
        assert_eq!(b.depth[0], 5.0);
        assert_eq!(b.force[0], 10.0);
        assert_eq!(b.phase[45], Phase::Loading);
        assert_eq!(b.depth[45], (495.0 + 499.0) / 2.0);
        assert_eq!(b.phase[46], Phase::Hold);
        assert_eq!(b.depth[46], 505.0);
        assert!((b.time[46] - 50.5).abs() < 1e-12);
    }
}
