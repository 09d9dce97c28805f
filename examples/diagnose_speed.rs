//! Speed of `keyhole diagnose`: one 2,000-sample recording per protocol
//! analysed with the whole catalogue. Prints the wall time of each analysis
//! (the target is ≤ 30 s in release).
//!
//! `cargo run --release --example diagnose_speed`

use keyhole::identify::diagnose::{self, hypotheses::Kind};
use keyhole::identify::synth;
use keyhole::io::recording::Recording;

fn main() {
    println!("{:<44} {:>8} {:>10} {:>11} {:>24}", "hidden effect", "samples", "seconds", "hypotheses", "verdict");
    for (kind, seed) in [(Kind::ViscoelasticRelaxation, 11), (Kind::Preconditioning, 12), (Kind::None, 13)] {
        let case = synth::generate(kind, seed, 2000).expect("case generates");
        let recs: Vec<Recording> =
            case.recordings.iter().map(|r| Recording::parse(&r.to_csv_string(), "speed.csv").expect("reads")).collect();
        let t = std::time::Instant::now();
        let d = diagnose::diagnose(&recs, &diagnose::Options::default(), None).expect("diagnosis runs");
        println!(
            "{:<44} {:>8} {:>10.2} {:>11} {:>24}",
            format!("{} ({})", kind.id(), case.truth.protocol.name()),
            d.samples.len(),
            t.elapsed().as_secs_f64(),
            d.hypotheses.len(),
            d.verdict.id()
        );
    }
}
