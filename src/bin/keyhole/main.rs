//! The `keyhole` command line: thin wrappers over the library.
//!
//! This binary owns the command line and nothing else: [`args`] declares
//! the flags, [`commands`] holds one file per subcommand (each parses
//! nothing, calls the library's public API and prints), and [`progress`]
//! shows the library's [`keyhole::identify::Progress`] as a terminal bar.
//! The physics, the fits and the files' formats belong to the library.

/// `println!` for the report on stdout: a reader that went away (`keyhole
/// fit … --json | head`) ends the run quietly with success, as in ripgrep,
/// instead of the panic `println!` gives on a broken pipe.
macro_rules! say {
    ($($arg:tt)*) => { $crate::stdout_line(format_args!($($arg)*), true) };
}

/// `print!` (no newline) with [`say!`]'s handling of a broken pipe.
macro_rules! say_raw {
    ($($arg:tt)*) => { $crate::stdout_line(format_args!($($arg)*), false) };
}

mod args;
mod commands;
mod progress;

/// Writes one piece of the report to stdout; on a broken pipe exits 0 (the
/// reader has what it wanted), on any other write error exits 1 naming it.
fn stdout_line(text: std::fmt::Arguments, newline: bool) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let result = out.write_fmt(text).and_then(|_| if newline { out.write_all(b"\n") } else { Ok(()) });
    match result.and_then(|_| out.flush()) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => {
            eprintln!("keyhole: error: cannot write the report to standard output: {e}");
            std::process::exit(1);
        }
    }
}

use args::{Cli, Command};
use clap::Parser;

fn main() {
    let cli = Cli::parse();
    // Before any thread: the graphics drivers want a private runtime directory.
    #[cfg(feature = "gui")]
    if matches!(cli.command, None | Some(Command::Render(_))) {
        keyhole::render::environment::prepare_runtime_dir();
    }
    let result = match cli.command {
        Some(Command::Indent(a)) => commands::indent::run(a),
        Some(Command::Fit(a)) => commands::fit::run(a),
        Some(Command::Compress(a)) => commands::compress::run(a),
        Some(Command::Shear(a)) => commands::shear::run(a),
        Some(Command::Diagnose(a)) => commands::diagnose::run(a),
        Some(Command::Synth(a)) => commands::synth::run(a),
        Some(Command::Import(a)) => commands::import::run(a),
        #[cfg(feature = "gui")]
        Some(Command::Render(a)) => commands::render::run(a),
        #[cfg(feature = "gui")]
        None => commands::simulator::run(cli.simulator),
        #[cfg(not(feature = "gui"))]
        None => {
            Err(anyhow::anyhow!("this keyhole was built without the `gui` feature; name a subcommand (see --help)"))
        }
    };
    if let Err(e) = result {
        eprintln!("keyhole: error: {e:#}");
        std::process::exit(1);
    }
}
