//! `keyhole synth`: synthetic recordings with hidden effects (one, or two
//! joined by `+`) and their truth file, or the blind evaluation of
//! `diagnose` on seeded single and compound cases.

use crate::args::SynthArgs;
use crate::commands::shared::check_writable;
use crate::progress::Bar;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

pub fn run(a: SynthArgs) -> Result<()> {
    use keyhole::identify::diagnose::hypotheses::Kind;
    use keyhole::identify::synth;
    if let Some(n) = a.evaluate {
        use keyhole::bounds::{count_at_most, MAX_EVALUATION_CASES};
        count_at_most("--evaluate", n, MAX_EVALUATION_CASES)?;
        count_at_most("--compound", a.compound, MAX_EVALUATION_CASES)?;
        if n + a.compound == 0 {
            bail!("--evaluate needs at least one case");
        }
        if a.samples < 60 || a.samples > synth::MAX_SAMPLES {
            bail!("--samples {} is outside the range 60 to {}", a.samples, synth::MAX_SAMPLES);
        }
        let total = (n + a.compound) as u64;
        let bar = Bar::counter(false, total, "{bar:30} {pos}/{len} cases ({elapsed})", None);
        let started = std::time::Instant::now();
        let ev = synth::evaluate(n, a.compound, a.seed, a.samples, Some(&bar)).map_err(|e| anyhow::anyhow!(e))?;
        bar.finish_and_clear();
        say!(
            "blind evaluation: {n} single and {} compound cases, seed {}, {} samples each, {:.1} s",
            a.compound,
            a.seed,
            a.samples,
            started.elapsed().as_secs_f64()
        );
        say_raw!("{}", ev.report());
        return Ok(());
    }
    let catalogue = || Kind::ALL.iter().map(|k| k.id()).collect::<Vec<_>>().join(", ");
    let kinds: Vec<Kind> = a
        .effect
        .split('+')
        .map(|id| {
            Kind::from_id(id.trim())
                .with_context(|| format!("unknown effect `{}` in --effect; the catalogue is: {}", id, catalogue()))
        })
        .collect::<Result<_>>()?;
    let out = a.out.as_ref().context("--out is required without --evaluate")?;
    let case = synth::generate_effects(&kinds, a.seed, a.samples)?;
    let stem = out.with_extension("");
    let paths: Vec<PathBuf> = if case.recordings.len() == 1 {
        vec![out.clone()]
    } else {
        (1..=case.recordings.len()).map(|i| PathBuf::from(format!("{}-{i}.csv", stem.display()))).collect()
    };
    let truth_path = PathBuf::from(format!("{}.truth.json", stem.display()));
    for p in paths.iter().chain([&truth_path]) {
        check_writable(&Some(p.clone()), a.force)?;
    }
    for (r, p) in case.recordings.iter().zip(&paths) {
        r.write(p, a.force)?;
        eprintln!("wrote {}", p.display());
    }
    let t = &case.truth;
    let truth = serde_json::json!({
        "effect": t.effect.id(),
        "effects": t.effects.iter().map(|k| k.id()).collect::<Vec<_>>(),
        "protocol": t.protocol.name(),
        "mu_N_per_mm": t.mu,
        "gamma": t.gamma,
        "offset_N": t.offset_n,
        "noise_N": t.noise_n,
        "params": t.params.iter().map(|(n, v)| (n.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        "main": t.main,
        "recordings": paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    keyhole::io::preset::write_new_file(&truth_path, serde_json::to_string_pretty(&truth)?.as_bytes(), a.force)
        .map_err(|e| anyhow::anyhow!(e.message(&truth_path)))?;
    eprintln!("wrote {}", truth_path.display());
    Ok(())
}
