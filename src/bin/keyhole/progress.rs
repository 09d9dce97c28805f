//! The library's [`Progress`] shown as an `indicatif` bar on a terminal's
//! stderr (hidden when stderr is not a terminal or the report goes to
//! stdout as JSON). Only the binary knows indicatif.

use keyhole::identify::Progress;
use std::io::IsTerminal;
use std::time::Duration;

/// A progress bar the library's long computations tick.
pub struct Bar(indicatif::ProgressBar);

impl Progress for Bar {
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
}

impl Bar {
    /// A spinner counting model evaluations behind `msg`; hidden if `quiet`
    /// or stderr is not a terminal.
    pub fn spinner(quiet: bool, msg: &str) -> Bar {
        if quiet || !std::io::stderr().is_terminal() {
            return Bar(indicatif::ProgressBar::hidden());
        }
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg} ({pos} model evaluations, {elapsed})")
                .expect("template"),
        );
        bar.set_message(msg.to_string());
        bar.enable_steady_tick(Duration::from_millis(100));
        Bar(bar)
    }

    /// A bar of `len` steps drawn by `template`, redrawn every `tick` if
    /// given; hidden if `quiet` or stderr is not a terminal.
    pub fn counter(quiet: bool, len: u64, template: &str, tick: Option<Duration>) -> Bar {
        if quiet || !std::io::stderr().is_terminal() {
            return Bar(indicatif::ProgressBar::hidden());
        }
        let bar = indicatif::ProgressBar::new(len);
        bar.set_style(indicatif::ProgressStyle::with_template(template).expect("template"));
        if let Some(t) = tick {
            bar.enable_steady_tick(t);
        }
        Bar(bar)
    }

    /// Clears the bar from the terminal.
    pub fn finish_and_clear(&self) {
        self.0.finish_and_clear();
    }
}
