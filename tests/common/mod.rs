//! Helpers shared by the integration tests: access to the shared reference
//! data, the seed's laws, the spleen scene's set-up and running the binary.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/data/reference-indentation/NAME` relative to the crate root.
pub fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/reference-indentation").join(name)
}

/// The three samples of seed 000, Section 4.3 (M = 20): (name, μ, γ, ε).
pub const SAMPLES: [(&str, f64, f64, f64); 3] = [
    ("cap1", 0.174839, 2.68764, -0.137631),
    ("cap2", 0.041384, 0.91093, -0.128896),
    ("cap3", 0.019192, 1.05071, -0.051323),
];

/// A noisy Fung–Demiray loading curve `(depths, forces)` of `n` points on
/// 0–16 mm (the seed's rig), generated at a much tighter tolerance (1e-12)
/// than the fitter's (1e-8), with Gaussian noise of standard deviation
/// `noise` × the largest force (seeded: the same curve every run).
pub fn noisy_curve(mu: f64, gamma: f64, offset: f64, n: usize, noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    use keyhole::identify::fit;
    use keyhole::mechanics::material::LawKind;
    use keyhole::mechanics::membrane::{Geometry, SolverOptions};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let d: Vec<f64> = (1..=n).map(|i| 16.0 * i as f64 / n as f64).collect();
    let rtol = SolverOptions::with_rtol(1e-12);
    let f = fit::indentation_curve(LawKind::FungDemiray, &[mu, gamma], offset, Geometry::SEED_RIG, &d, rtol)
        .expect("the seed's laws solve on 0-16 mm");
    let fmax = f.iter().copied().fold(0.0, f64::max);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise * fmax).expect("a finite noise level");
    (d, f.iter().map(|v| v + normal.sample(&mut rng)).collect())
}

/// cap1's capsule law (seed 000's stiffest sample), the tests' usual tissue.
pub fn cap1_law() -> keyhole::mechanics::material::FungDemiray {
    let (_, mu, gamma, _) = SAMPLES[0];
    keyhole::mechanics::material::FungDemiray::new(mu, gamma).expect("cap1 is a valid law")
}

/// cap2's capsule law (seed 000's softest membrane), the stepped scenes' tissue.
pub fn cap2_law() -> keyhole::mechanics::material::FungDemiray {
    let (_, mu, gamma, _) = SAMPLES[1];
    keyhole::mechanics::material::FungDemiray::new(mu, gamma).expect("cap2 is a valid law")
}

/// The simulator's coarse spleen (resolution 4, 8 mm lattice, default
/// attachment) with its highest capsule node near the axis: (organ, node,
/// the node's rest position).
pub fn coarse_spleen() -> (keyhole::sim::spleen::OrganBody, usize, glam::DVec3) {
    use keyhole::sim::spleen::{Attachment, OrganBody};
    let organ = OrganBody::bundled_spleen(4, 8.0, Attachment::default()).expect("the bundled spleen builds");
    let top = organ.top_node_near(0.0, 0.0, f64::INFINITY).expect("the spleen has a top node");
    let p = glam::DVec3::from_array(organ.tets.vertices[top]);
    (organ, top, p)
}

/// The 10 mm ball probe at `pose`.
pub fn ball_probe(pose: keyhole::sim::instrument::TrocarPose) -> keyhole::sim::instrument::Instrument {
    use keyhole::sim::instrument::{Instrument, TipShape};
    Instrument { shape: TipShape::BallProbe { radius: 10.0 }, pose }
}

/// The stepped scene of `organ` with capsule law `capsule`, the default
/// interior and attachment and the instruments `tools`, in the abdominal
/// cavity or not.
pub fn stepped<'l>(
    organ: keyhole::sim::spleen::OrganBody,
    capsule: &'l keyhole::mechanics::material::FungDemiray,
    tools: Vec<keyhole::sim::instrument::Instrument>,
    cavity: bool,
) -> keyhole::sim::spleen::Simulation<'l> {
    use keyhole::engine::interior::Demiray3d;
    use keyhole::sim::spleen::{Attachment, SceneSetup, Simulation};
    Simulation::new(
        organ,
        capsule,
        Demiray3d::spleen_default(),
        SceneSetup::elastic(Attachment::default(), tools, cavity),
    )
    .expect("the stepped scene builds")
}

/// Reads a `# key: value` + CSV file into (metadata, header, rows).
/// Metadata pairs, header cells and numeric rows of a table file.
pub type Table = (Vec<(String, String)>, Vec<String>, Vec<Vec<f64>>);

pub fn read_table(path: &std::path::Path) -> Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut meta = vec![];
    let mut header = vec![];
    let mut rows = vec![];
    for line in text.lines() {
        if let Some(m) = line.strip_prefix('#') {
            if let Some((k, v)) = m.split_once(':') {
                meta.push((k.trim().to_string(), v.trim().to_string()));
            }
        } else if header.is_empty() {
            header = line.split(',').map(|s| s.trim().to_string()).collect();
        } else if !line.trim().is_empty() {
            rows.push(line.split(',').map(|s| s.trim().parse::<f64>().unwrap()).collect());
        }
    }
    (meta, header, rows)
}

pub fn meta_f64(meta: &[(String, String)], key: &str) -> f64 {
    meta.iter().find(|(k, _)| k == key).unwrap_or_else(|| panic!("no {key}")).1.parse().unwrap()
}

/// Runs the `keyhole` binary of this build with `args`.
pub fn keyhole(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_keyhole")).args(args).output().expect("run keyhole")
}

/// Runs the `keyhole` binary with the whitespace-separated words of `line`,
/// each `{}` replaced by the next of `paths` (whole, spaces and all).
pub fn keyhole_line(line: &str, paths: &[&std::path::Path]) -> std::process::Output {
    let mut paths = paths.iter();
    let args: Vec<std::ffi::OsString> = line
        .split_whitespace()
        .map(|w| match w {
            "{}" => paths.next().expect("a path for every {}").as_os_str().to_owned(),
            w => w.into(),
        })
        .collect();
    assert!(paths.next().is_none(), "more paths than {{}} in `{line}`");
    std::process::Command::new(env!("CARGO_BIN_EXE_keyhole")).args(args).output().expect("run keyhole")
}

/// A command's standard output as text.
pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A command's standard error as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Whether `path` holds a PNG of some substance (over 1000 bytes).
pub fn is_png(path: &std::path::Path) -> bool {
    std::fs::read(path).map(|b| b.len() > 1000 && b.starts_with(b"\x89PNG")).unwrap_or(false)
}
