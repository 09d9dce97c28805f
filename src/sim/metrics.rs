//! Exercise metrics, as laparoscopic box trainers and their virtual-reality
//! successors report them, and their export.
//!
//! This module owns the bookkeeping of one exercise: it is fed one
//! [`Sample`] per physics step (or per frame) and keeps
//! * the elapsed time;
//! * per instrument tip: the **path length** `Σ |p_k − p_{k−1}|`, the motion
//!   measure of motion-tracking assessment (the Imperial College Surgical
//!   Assessment Device, ICSAD, and its successors), and the **economy of
//!   motion** `ideal / actual path length` in `(0, 1]`, 1 being perfectly
//!   direct; the ideal path is the straight line from the first to the last
//!   tip position unless the exercise states its own ideal path length
//!   ([`Exercise::set_ideal_path`]), the convention of VR trainers that
//!   score "motion economy" against a reference path;
//! * the **maximum tip force** `max |F|` and the **time above the force
//!   limit** (the force-feedback measures of instrumented box trainers);
//! * **capsule over-stress events**: distinct episodes in which the largest
//!   membrane tension ratio (tension over the preset's damage tension,
//!   [`crate::io::preset::bundled::damage_tension`]) exceeds 1; an episode ends only
//!   when the ratio falls below a release level (0.9 by default), so a ratio
//!   hovering around 1 counts once, not at every crossing (hysteresis);
//! * the probe's force–depth trace, exportable as a
//!   [`crate::io::recording::Recording`] in the shared format.
//!
//! Time intervals are attributed by their end sample: the interval
//! `(t_{k−1}, t_k]` is "above the limit" if the force at `t_k` is, because a
//! physics step reports the force at the end of the interval it computed.
//! Export (CSV, JSON) never replaces an existing file unless asked.

use crate::sim::instrument::TrocarPose;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Force bands of the on-screen gauge and the limit of "time above".
///
/// The defaults are placeholders sized to the spleen scene (the default
/// preset's probe feels about 1 N at a few millimetres of indentation), not
/// clinical limits: an exercise sets its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Start of the caution band (N).
    pub caution_n: f64,
    /// Start of the danger band, and the limit of "time above" (N).
    pub limit_n: f64,
    /// An over-stress episode ends when the tension ratio falls below this.
    pub stress_release: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self { caution_n: 1.0, limit_n: 2.0, stress_release: 0.9 }
    }
}

/// Band of a force on the gauge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ForceBand {
    Safe,
    Caution,
    Danger,
}

impl Thresholds {
    pub fn band(&self, force_n: f64) -> ForceBand {
        if force_n >= self.limit_n {
            ForceBand::Danger
        } else if force_n >= self.caution_n {
            ForceBand::Caution
        } else {
            ForceBand::Safe
        }
    }

    fn validate(&self) -> Result<(), MetricsError> {
        let ok = self.caution_n.is_finite()
            && self.limit_n.is_finite()
            && 0.0 <= self.caution_n
            && self.caution_n <= self.limit_n
            && self.stress_release > 0.0
            && self.stress_release <= 1.0;
        if ok {
            Ok(())
        } else {
            Err(MetricsError::BadThresholds(*self))
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    #[error("thresholds must satisfy 0 ≤ caution ≤ limit (finite) and 0 < release ≤ 1, got {0:?}")]
    BadThresholds(Thresholds),
    #[error(
        "sample at t = {time} s: expected {expected} instrument tips and forces, got {tips} tips and {forces} forces"
    )]
    WrongCount { time: f64, expected: usize, tips: usize, forces: usize },
    #[error("sample at t = {time} s: {what} is not finite")]
    NotFinite { time: f64, what: &'static str },
    #[error("sample time {time} s is before the previous sample's {previous} s")]
    TimeBackwards { time: f64, previous: f64 },
    #[error("no instrument {index} (the exercise has {count})")]
    NoInstrument { index: usize, count: usize },
    #[error("ideal path length must be positive and finite, got {0} mm")]
    BadIdealPath(f64),
    #[error("the probe trace has {rows} samples in contact; a recording needs at least 3")]
    TraceTooShort { rows: usize },
    #[error("{} exists; pass --force to overwrite it", path.display())]
    WouldOverwrite { path: PathBuf },
    #[error("{}: cannot write: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("cannot format the metrics as CSV: {0}")]
    Csv(String),
    #[error(transparent)]
    Recording(#[from] crate::io::recording::RecordingError),
}

/// What the exercise is fed once per step or frame.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Simulated (or exercise) time (s), non-decreasing.
    pub time: f64,
    /// Tip positions (mm), in instrument order.
    pub tips: &'a [DVec3],
    /// Force on each tip (N), in instrument order.
    pub forces: &'a [DVec3],
    /// Largest capsule tension over its damage tension (dimensionless).
    pub max_tension_ratio: f64,
}

#[derive(Debug, Clone, Default)]
struct Track {
    first: Option<DVec3>,
    last: Option<DVec3>,
    path: f64,
    max_force: f64,
    time_above: f64,
    ideal: Option<f64>,
}

#[derive(Debug, Clone, Default)]
struct OverStress {
    active: bool,
    events: usize,
    time: f64,
    peak: f64,
}

/// One exercise being recorded.
#[derive(Debug, Clone)]
pub struct Exercise {
    thresholds: Thresholds,
    names: Vec<String>,
    tracks: Vec<Track>,
    first_time: Option<f64>,
    last_time: Option<f64>,
    stress: OverStress,
    probe: ProbeTrace,
}

/// Per-instrument results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstrumentReport {
    pub name: String,
    pub path_length_mm: f64,
    /// The ideal path the economy is measured against (mm).
    pub ideal_path_mm: f64,
    /// `ideal / path length`; absent while the tip has not moved.
    pub economy_of_motion: Option<f64>,
    pub max_force_n: f64,
    pub time_above_limit_s: f64,
}

/// The exercise's results, as exported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub elapsed_s: f64,
    pub thresholds: Thresholds,
    pub instruments: Vec<InstrumentReport>,
    pub over_stress_events: usize,
    pub over_stress_time_s: f64,
    pub peak_tension_ratio: f64,
}

impl Exercise {
    /// An exercise with the named instruments (e.g. `["probe", "grasper"]`).
    pub fn new(names: &[&str], thresholds: Thresholds) -> Result<Self, MetricsError> {
        thresholds.validate()?;
        Ok(Self {
            thresholds,
            names: names.iter().map(|s| s.to_string()).collect(),
            tracks: vec![Track::default(); names.len()],
            first_time: None,
            last_time: None,
            stress: OverStress::default(),
            probe: ProbeTrace::default(),
        })
    }

    pub fn thresholds(&self) -> Thresholds {
        self.thresholds
    }

    /// States the exercise's ideal tip path for instrument `index` (mm),
    /// replacing the straight line from first to last position.
    pub fn set_ideal_path(&mut self, index: usize, ideal_mm: f64) -> Result<(), MetricsError> {
        if !(ideal_mm > 0.0 && ideal_mm.is_finite()) {
            return Err(MetricsError::BadIdealPath(ideal_mm));
        }
        let count = self.tracks.len();
        self.tracks.get_mut(index).ok_or(MetricsError::NoInstrument { index, count })?.ideal = Some(ideal_mm);
        Ok(())
    }

    /// Adds one sample. A malformed sample is rejected whole (nothing of it
    /// is counted).
    pub fn record(&mut self, s: Sample) -> Result<(), MetricsError> {
        let n = self.tracks.len();
        if s.tips.len() != n || s.forces.len() != n {
            return Err(MetricsError::WrongCount {
                time: s.time,
                expected: n,
                tips: s.tips.len(),
                forces: s.forces.len(),
            });
        }
        let finite = |ok: bool, what| if ok { Ok(()) } else { Err(MetricsError::NotFinite { time: s.time, what }) };
        finite(s.time.is_finite(), "the time")?;
        finite(s.tips.iter().all(|p| p.is_finite()), "a tip position")?;
        finite(s.forces.iter().all(|f| f.is_finite()), "a tip force")?;
        finite(s.max_tension_ratio.is_finite(), "the tension ratio")?;
        if let Some(previous) = self.last_time {
            if s.time < previous {
                return Err(MetricsError::TimeBackwards { time: s.time, previous });
            }
        }
        let dt = self.last_time.map_or(0.0, |t| s.time - t);
        self.first_time.get_or_insert(s.time);
        self.last_time = Some(s.time);
        for ((track, &p), f) in self.tracks.iter_mut().zip(s.tips).zip(s.forces) {
            if let Some(q) = track.last {
                track.path += (p - q).length();
            }
            track.first.get_or_insert(p);
            track.last = Some(p);
            let f = f.length();
            track.max_force = track.max_force.max(f);
            if f > self.thresholds.limit_n {
                track.time_above += dt;
            }
        }
        let st = &mut self.stress;
        let r = s.max_tension_ratio;
        st.peak = st.peak.max(r);
        if !st.active && r > 1.0 {
            st.active = true;
            st.events += 1;
        } else if st.active && r < self.thresholds.stress_release {
            st.active = false;
        }
        if st.active {
            st.time += dt;
        }
        Ok(())
    }

    /// The results so far.
    pub fn report(&self) -> Report {
        let instruments = self
            .names
            .iter()
            .zip(&self.tracks)
            .map(|(name, t)| {
                let straight = match (t.first, t.last) {
                    (Some(a), Some(b)) => (b - a).length(),
                    _ => 0.0,
                };
                let ideal = t.ideal.unwrap_or(straight);
                InstrumentReport {
                    name: name.clone(),
                    path_length_mm: t.path,
                    ideal_path_mm: ideal,
                    // Never more than 1: a stated ideal longer than the path
                    // taken means the exercise was not completed, not that
                    // the motion was better than ideal.
                    economy_of_motion: (t.path > 0.0).then(|| (ideal / t.path).min(1.0)),
                    max_force_n: t.max_force,
                    time_above_limit_s: t.time_above,
                }
            })
            .collect();
        Report {
            elapsed_s: match (self.first_time, self.last_time) {
                (Some(a), Some(b)) => b - a,
                _ => 0.0,
            },
            thresholds: self.thresholds,
            instruments,
            over_stress_events: self.stress.events,
            over_stress_time_s: self.stress.time,
            peak_tension_ratio: self.stress.peak,
        }
    }

    /// Whether the capsule is over-stressed now (inside an episode).
    pub fn over_stressed(&self) -> bool {
        self.stress.active
    }

    /// Feeds the probe's force–depth trace: its pose, the force on its tip
    /// and whether it touches tissue. See [`ProbeTrace`].
    pub fn record_probe(
        &mut self,
        time: f64,
        pose: &TrocarPose,
        force: DVec3,
        in_contact: bool,
    ) -> Result<(), MetricsError> {
        self.probe.record(time, pose, force, in_contact)
    }

    pub fn probe_trace(&self) -> &ProbeTrace {
        &self.probe
    }
}

/// The probe's force–depth trace: from the first step in contact, the time
/// since contact, the tip's displacement along the probe axis from the
/// contact point `d = (tip − p₀)·a₀` (`a₀` the shaft direction at contact,
/// into the body) and the force along the axis `−F·a₀` (positive when the
/// tissue resists the push) — the quantities of the seed's indentation rig
/// (seed 000, Section 2.1), so the trace reads like a rig recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProbeTrace {
    contact: Option<(f64, DVec3, DVec3)>,
    pub time_s: Vec<f64>,
    pub depth_mm: Vec<f64>,
    pub force_n: Vec<f64>,
}

impl ProbeTrace {
    fn record(&mut self, time: f64, pose: &TrocarPose, force: DVec3, in_contact: bool) -> Result<(), MetricsError> {
        let finite = |ok: bool, what| if ok { Ok(()) } else { Err(MetricsError::NotFinite { time, what }) };
        finite(time.is_finite(), "the time")?;
        finite(pose.tip().is_finite() && pose.direction.is_finite(), "the probe pose")?;
        finite(force.is_finite(), "the probe force")?;
        if self.contact.is_none() && in_contact {
            self.contact = Some((time, pose.tip(), pose.direction));
        }
        let Some((t0, p0, axis)) = self.contact else { return Ok(()) };
        if let Some(&previous) = self.time_s.last() {
            if time - t0 < previous {
                return Err(MetricsError::TimeBackwards { time, previous: previous + t0 });
            }
        }
        self.time_s.push(time - t0);
        self.depth_mm.push((pose.tip() - p0).dot(axis));
        self.force_n.push(-force.dot(axis));
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The trace as a recording in the shared format (time, displacement,
    /// force). The format requires a clamp radius; the simulated organ has
    /// none, so the caller gives the radius of the organ's support
    /// (`support_radius_mm`, e.g. the hilum attachment radius) and the
    /// metadata says what it is.
    pub fn to_recording(
        &self,
        probe_radius_mm: f64,
        support_radius_mm: f64,
    ) -> Result<crate::io::recording::Recording, MetricsError> {
        if self.len() < 3 {
            return Err(MetricsError::TraceTooShort { rows: self.len() });
        }
        let mut r = crate::io::recording::Recording::new(
            probe_radius_mm,
            support_radius_mm,
            self.depth_mm.clone(),
            self.force_n.clone(),
        );
        r.time_s = Some(self.time_s.clone());
        r.set_meta("sample", "keyhole simulator probe");
        r.set_meta("source", "keyhole interactive simulator: probe force-depth trace from first contact");
        r.set_meta(
            "clamp_radius_note",
            "not a clamped membrane: the organ is held by hilum springs within this radius",
        );
        Ok(r)
    }

    /// Writes the recording; refuses to replace a file unless `overwrite`.
    pub fn write_recording(
        &self,
        path: &Path,
        probe_radius_mm: f64,
        support_radius_mm: f64,
        overwrite: bool,
    ) -> Result<(), MetricsError> {
        Ok(self.to_recording(probe_radius_mm, support_radius_mm)?.write(path, overwrite)?)
    }
}

/// The CSV columns, one row per instrument (exercise-wide values repeated so
/// that each row stands alone in a spreadsheet).
const CSV_HEADER: [&str; 13] = [
    "instrument",
    "elapsed_s",
    "path_length_mm",
    "ideal_path_mm",
    "economy_of_motion",
    "max_force_N",
    "time_above_limit_s",
    "force_limit_N",
    "caution_N",
    "over_stress_events",
    "over_stress_time_s",
    "peak_tension_ratio",
    "stress_release_ratio",
];

impl Report {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report of finite numbers serialises")
    }

    pub fn to_csv(&self) -> Result<String, MetricsError> {
        let mut w = csv::Writer::from_writer(vec![]);
        let err = |e: csv::Error| MetricsError::Csv(e.to_string());
        w.write_record(CSV_HEADER).map_err(err)?;
        let t = self.thresholds;
        for i in &self.instruments {
            let row = [
                i.name.clone(),
                self.elapsed_s.to_string(),
                i.path_length_mm.to_string(),
                i.ideal_path_mm.to_string(),
                i.economy_of_motion.map(|e| e.to_string()).unwrap_or_default(),
                i.max_force_n.to_string(),
                i.time_above_limit_s.to_string(),
                t.limit_n.to_string(),
                t.caution_n.to_string(),
                self.over_stress_events.to_string(),
                self.over_stress_time_s.to_string(),
                self.peak_tension_ratio.to_string(),
                t.stress_release.to_string(),
            ];
            w.write_record(&row).map_err(err)?;
        }
        let bytes = w.into_inner().map_err(|e| MetricsError::Csv(e.to_string()))?;
        Ok(String::from_utf8(bytes).expect("CSV of UTF-8 fields is UTF-8"))
    }

    /// Writes the CSV and/or JSON export; an existing file is replaced only
    /// with `overwrite`. Both paths are checked before either is written.
    pub fn write(&self, csv: Option<&Path>, json: Option<&Path>, overwrite: bool) -> Result<(), MetricsError> {
        if !overwrite {
            if let Some(p) = [csv, json].into_iter().flatten().find(|p| p.exists()) {
                return Err(MetricsError::WouldOverwrite { path: p.into() });
            }
        }
        if let Some(p) = csv {
            write_file(p, self.to_csv()?.as_bytes(), overwrite)?;
        }
        if let Some(p) = json {
            write_file(p, self.to_json().as_bytes(), overwrite)?;
        }
        Ok(())
    }
}

fn write_file(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), MetricsError> {
    crate::io::preset::write_new_file(path, bytes, overwrite).map_err(|e| match e {
        crate::io::preset::WriteError::Exists => MetricsError::WouldOverwrite { path: path.into() },
        crate::io::preset::WriteError::Io(source) => MetricsError::Io { path: path.into(), source },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::instrument::TrocarPose;

    fn exercise() -> Exercise {
        Exercise::new(&["probe", "grasper"], Thresholds::default()).unwrap()
    }

    fn feed(e: &mut Exercise, t: f64, tips: [DVec3; 2], forces: [DVec3; 2], ratio: f64) {
        e.record(Sample { time: t, tips: &tips, forces: &forces, max_tension_ratio: ratio }).unwrap();
    }

    #[test]
    fn path_length_and_economy_of_an_l_shaped_path() {
        let mut e = exercise();
        let z = DVec3::ZERO;
        // Probe: (0,0,0) → (3,0,0) → (3,4,0): path 7, straight line 5.
        // Grasper stays put.
        let g = DVec3::new(10.0, 0.0, 0.0);
        feed(&mut e, 1.0, [DVec3::ZERO, g], [z, z], 0.0);
        feed(&mut e, 1.5, [DVec3::new(3.0, 0.0, 0.0), g], [z, z], 0.0);
        feed(&mut e, 2.5, [DVec3::new(3.0, 4.0, 0.0), g], [z, z], 0.0);
        let r = e.report();
        assert_eq!(r.elapsed_s, 1.5);
        let p = &r.instruments[0];
        assert_eq!(p.name, "probe");
        assert!((p.path_length_mm - 7.0).abs() < 1e-12);
        assert!((p.ideal_path_mm - 5.0).abs() < 1e-12);
        assert!((p.economy_of_motion.unwrap() - 5.0 / 7.0).abs() < 1e-12);
        // A tip that never moved has no economy (not NaN).
        assert_eq!(r.instruments[1].path_length_mm, 0.0);
        assert_eq!(r.instruments[1].economy_of_motion, None);
        // A stated ideal path replaces the straight line.
        e.set_ideal_path(0, 3.5).unwrap();
        assert!((e.report().instruments[0].economy_of_motion.unwrap() - 0.5).abs() < 1e-12);
        assert!(e.set_ideal_path(0, 0.0).is_err());
        assert!(e.set_ideal_path(5, 1.0).is_err());
        // Out and back: straight line 0, economy 0.
        let mut e = exercise();
        for (t, x) in [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)] {
            feed(&mut e, t, [DVec3::new(x, 0.0, 0.0), g], [z, z], 0.0);
        }
        assert_eq!(e.report().instruments[0].path_length_mm, 4.0);
        assert_eq!(e.report().instruments[0].economy_of_motion, Some(0.0));
    }

    #[test]
    fn max_force_and_time_above_the_limit() {
        let mut e = exercise();
        let p = [DVec3::ZERO; 2];
        // Limit 2 N. Forces at t = 0, 0.1, 0.3, 0.6, 1.0: 0, 3, 2.5, 1, 4 (N,
        // along different axes). Intervals ending above 2 N: (0, 0.1],
        // (0.1, 0.3], (0.6, 1.0] → 0.1 + 0.2 + 0.4 = 0.7 s.
        let forces = [
            DVec3::ZERO,
            DVec3::new(0.0, 3.0, 0.0),
            DVec3::new(1.5, 2.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(0.0, 0.0, 4.0),
        ];
        for (t, f) in [0.0, 0.1, 0.3, 0.6, 1.0].into_iter().zip(forces) {
            feed(&mut e, t, p, [f, DVec3::ZERO], 0.0);
        }
        let r = e.report();
        assert!((r.instruments[0].time_above_limit_s - 0.7).abs() < 1e-12);
        assert_eq!(r.instruments[0].max_force_n, 4.0);
        assert_eq!(r.instruments[1].time_above_limit_s, 0.0);
        let t = Thresholds::default();
        assert_eq!(t.band(0.5), ForceBand::Safe);
        assert_eq!(t.band(1.5), ForceBand::Caution);
        assert_eq!(t.band(2.0), ForceBand::Danger);
    }

    #[test]
    fn over_stress_episodes_count_once_with_hysteresis() {
        let mut e = exercise();
        let p = [DVec3::ZERO; 2];
        // Noise around 1 (1.01, 0.99, 1.02, 0.95) is one episode; it ends at
        // 0.85 (< 0.9); a second episode starts at 1.2.
        let ratios = [0.5, 1.01, 0.99, 1.02, 0.95, 0.85, 0.98, 1.2, 0.7];
        for (k, r) in ratios.into_iter().enumerate() {
            feed(&mut e, k as f64 * 0.5, p, [DVec3::ZERO; 2], r);
        }
        let r = e.report();
        assert_eq!(r.over_stress_events, 2);
        assert_eq!(r.peak_tension_ratio, 1.2);
        // Episode one spans the intervals ending at samples 1–4 (2 s),
        // episode two the interval ending at sample 7 (0.5 s).
        assert!((r.over_stress_time_s - 2.5).abs() < 1e-12, "{}", r.over_stress_time_s);
        assert!(!e.over_stressed());
    }

    #[test]
    fn malformed_samples_are_rejected_whole() {
        let mut e = exercise();
        let ok = [DVec3::ZERO; 2];
        feed(&mut e, 1.0, ok, ok, 0.0);
        let one = [DVec3::ZERO];
        assert!(matches!(
            e.record(Sample { time: 2.0, tips: &one, forces: &ok, max_tension_ratio: 0.0 }),
            Err(MetricsError::WrongCount { .. })
        ));
        let nan = [DVec3::new(f64::NAN, 0.0, 0.0), DVec3::ZERO];
        let err = e.record(Sample { time: 2.0, tips: &nan, forces: &ok, max_tension_ratio: 0.0 }).unwrap_err();
        assert!(err.to_string().contains("tip position is not finite"), "{err}");
        assert!(matches!(
            e.record(Sample { time: 0.5, tips: &ok, forces: &ok, max_tension_ratio: 0.0 }),
            Err(MetricsError::TimeBackwards { .. })
        ));
        assert_eq!(e.report().elapsed_s, 0.0);
        let bad = Thresholds { caution_n: 3.0, limit_n: 2.0, stress_release: 0.9 };
        assert!(Exercise::new(&["a"], bad).is_err());
    }

    #[test]
    fn probe_trace_starts_at_contact_and_measures_along_the_axis() {
        let mut e = exercise();
        // A probe tilted in the x–z plane, moving along its own axis.
        let axis = DVec3::new(0.6, 0.0, -0.8);
        let pose = |ins: f64| TrocarPose {
            pivot: DVec3::new(0.0, 0.0, 100.0),
            direction: axis,
            insertion: ins,
            roll: 0.0,
            jaw: 0.0,
        };
        e.record_probe(0.0, &pose(90.0), DVec3::ZERO, false).unwrap();
        assert!(e.probe_trace().is_empty());
        // Contact at insertion 100; force on the tip opposes the axis.
        for (k, ins) in [100.0, 101.0, 102.5, 103.0].into_iter().enumerate() {
            let f = -axis * 0.5 * (ins - 100.0) + DVec3::new(0.0, 0.3, 0.0);
            e.record_probe(0.1 * (k + 1) as f64, &pose(ins), f, true).unwrap();
        }
        let tr = e.probe_trace();
        assert_eq!(tr.len(), 4);
        for (got, want) in tr.depth_mm.iter().zip([0.0, 1.0, 2.5, 3.0]) {
            assert!((got - want).abs() < 1e-12);
        }
        for (got, want) in tr.force_n.iter().zip([0.0, 0.5, 1.25, 1.5]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert!((tr.time_s[3] - 0.3).abs() < 1e-12);
        let rec = tr.to_recording(10.0, 25.0).unwrap();
        let back = crate::io::recording::Recording::parse(&rec.to_csv_string(), "trace").unwrap();
        assert_eq!(back.displacement_mm, tr.depth_mm);
        assert_eq!(back.force_n, tr.force_n);
        assert_eq!(back.time_s.as_deref(), Some(&tr.time_s[..]));
        assert!(matches!(ProbeTrace::default().to_recording(1.0, 2.0), Err(MetricsError::TraceTooShort { rows: 0 })));
    }

    #[test]
    fn export_round_trips_and_never_overwrites() {
        let mut e = exercise();
        let z = DVec3::ZERO;
        feed(&mut e, 0.0, [z, z], [z, z], 0.0);
        feed(&mut e, 1.0, [DVec3::X, z], [DVec3::Z * 3.0, z], 1.5);
        let r = e.report();
        let back: Report = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(back, r);
        let csv = r.to_csv().unwrap();
        let mut reader = csv::Reader::from_reader(csv.as_bytes());
        assert_eq!(reader.headers().unwrap().iter().collect::<Vec<_>>(), CSV_HEADER);
        let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(&rows[0][0], "probe");
        assert_eq!(rows[0][2].parse::<f64>().unwrap(), 1.0);
        assert_eq!(&rows[1][4], "", "no economy for a tip that never moved");
        assert_eq!(rows[0][9].parse::<usize>().unwrap(), 1);

        let dir = tempfile::tempdir().unwrap();
        let (c, j) = (dir.path().join("m.csv"), dir.path().join("m.json"));
        std::fs::write(&j, "mine").unwrap();
        let err = r.write(Some(&c), Some(&j), false).unwrap_err();
        assert!(err.to_string().contains("pass --force"), "{err}");
        assert!(!c.exists(), "nothing is written when one target exists");
        assert_eq!(std::fs::read_to_string(&j).unwrap(), "mine");
        r.write(Some(&c), Some(&j), true).unwrap();
        assert_eq!(std::fs::read_to_string(&c).unwrap(), csv);
        let back: Report = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
        assert_eq!(back, r);
    }
}
