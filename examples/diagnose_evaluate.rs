//! The blind evaluation of `keyhole synth --evaluate N --compound M`, as an
//! example that builds without the CLI feature: `N` single and `M` compound
//! cases from a fixed seed, analysed from their CSV text only.
//!
//! `cargo run --release --example diagnose_evaluate -- 40 40 7 2000`
//! (arguments: singles, compounds, seed, samples per case)

fn main() {
    let arg = |i: usize, d: u64| std::env::args().nth(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (singles, compounds, seed, samples) =
        (arg(1, 40) as usize, arg(2, 40) as usize, arg(3, 7), arg(4, 2000) as usize);
    let started = std::time::Instant::now();
    let ev = keyhole::identify::synth::evaluate(singles, compounds, seed, samples, None).expect("evaluation runs");
    println!(
        "blind evaluation: {singles} single and {compounds} compound cases, seed {seed}, {samples} samples each, {:.1} s",
        started.elapsed().as_secs_f64()
    );
    print!("{}", ev.report());
}
