//! Speed of `keyhole diagnose`: 2,000-sample recordings analysed with the
//! whole catalogue, the forward search over pairs (and beyond) included.
//! Prints the wall time of each analysis on the threads rayon is given
//! (`RAYON_NUM_THREADS=1` for one core; the target is ≤ 30 s there).
//!
//! `RAYON_NUM_THREADS=1 cargo run --release --example diagnose_speed`

use keyhole::identify::diagnose;
use keyhole::identify::diagnose::hypotheses::Kind;
use keyhole::identify::synth;
use keyhole::io::recording::Recording;

fn main() {
    let samples: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    println!("{:<60} {:>8} {:>10} {:>11} {:>40}", "hidden effects", "samples", "seconds", "hypotheses", "named");
    // The last two: a slack membrane (the tension-field entry, whose nodes
    // are the dearest to solve) and a two-rate pair, where rate_dependence
    // is tried as well (2,000 samples over both recordings).
    let cases: [(&[Kind], u64); 6] = [
        (&[Kind::ViscoelasticRelaxation], 11),
        (&[Kind::Preconditioning], 12),
        (&[Kind::None], 13),
        (&[Kind::DisplacementOffset, Kind::ViscoelasticRelaxation], 14),
        (&[Kind::SlackMembrane], 15),
        (&[Kind::RateDependence, Kind::ViscoelasticRelaxation], 16),
    ];
    for (kinds, seed) in cases {
        let case = synth::generate_effects(kinds, seed, samples).expect("case generates");
        let recs: Vec<Recording> =
            case.recordings.iter().map(|r| Recording::parse(&r.to_csv_string(), "speed.csv").expect("reads")).collect();
        let t = std::time::Instant::now();
        let d = diagnose::diagnose(&recs, &diagnose::Options::default(), None).expect("diagnosis runs");
        let named: Vec<&str> = d.effects().iter().map(|k| k.id()).collect();
        println!(
            "{:<60} {:>8} {:>10.2} {:>11} {:>40}",
            format!("{} ({})", kinds.iter().map(|k| k.id()).collect::<Vec<_>>().join("+"), case.truth.protocol.name()),
            d.samples.len(),
            t.elapsed().as_secs_f64(),
            d.hypotheses.len(),
            if named.is_empty() { "none".to_string() } else { named.join("+") }
        );
    }
}
