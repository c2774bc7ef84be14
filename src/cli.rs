//! What every binary shares: turning a [`crate::Error`] into one line on stderr and the exit
//! status (2 for bad input, 1 for internal errors), catching panics so none reaches the user as
//! a backtrace, printing the outcome's one JSON line on stdout, and the terminal's side of a
//! run's progress ([`Terminal`]). The convention the binaries follow is [`crate::stage`]'s.

use crate::error::Result;
use crate::stage::{Outcome, Progress};

/// Run a binary's body. On error print `<binary>: <error>` on stderr and exit 2 (bad input) or
/// 1 (internal). On success print the outcome's JSON as one line on stdout.
pub fn run<O: Outcome>(binary: &str, body: impl FnOnce() -> Result<O> + std::panic::UnwindSafe) -> ! {
    let outcome = std::panic::catch_unwind(body);
    match outcome {
        Ok(Ok(o)) => {
            println!("{}", o.json());
            std::process::exit(0)
        }
        Ok(Err(e)) => {
            eprintln!("{binary}: {e}");
            std::process::exit(e.exit_code())
        }
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            eprintln!("{binary}: internal error: {msg}");
            std::process::exit(1)
        }
    }
}

/// A run's progress on the terminal: notes on stderr, and with a bar template the main loop as
/// an indicatif bar (which draws only when stderr is a terminal; notes are printed above it).
pub struct Terminal {
    template: Option<&'static str>,
    bar: std::sync::OnceLock<indicatif::ProgressBar>,
}

impl Terminal {
    /// Notes only.
    pub fn notes() -> Terminal {
        Terminal { template: None, bar: std::sync::OnceLock::new() }
    }
    /// Notes, and the loop as a bar drawn with this indicatif template.
    pub fn bar(template: &'static str) -> Terminal {
        Terminal { template: Some(template), bar: std::sync::OnceLock::new() }
    }
}

impl Progress for Terminal {
    fn note(&self, line: &str) {
        match self.bar.get() {
            Some(bar) => bar.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }
    fn start(&self, total: u64, position: u64) {
        let Some(template) = self.template else { return };
        let bar = self.bar.get_or_init(|| {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(indicatif::ProgressStyle::with_template(template).unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()));
            bar
        });
        bar.set_length(total);
        bar.set_position(position);
    }
    fn step(&self, position: u64, message: &str) {
        if let Some(bar) = self.bar.get() {
            bar.set_position(position);
            bar.set_message(message.to_string());
        }
    }
    fn finish(&self) {
        if let Some(bar) = self.bar.get() {
            bar.finish_and_clear();
        }
    }
}

/// Refuse a path that is not valid UTF-8 where the JSON line will name it (an output directory
/// or cache root): JSON strings are Unicode, and a lossy name would point elsewhere. Checked
/// before anything is written.
pub fn require_utf8(flag: &str, path: &std::path::Path) -> crate::error::Result<()> {
    if path.to_str().is_none() {
        return Err(crate::error::Error::input(
            path,
            format!("{flag}: the path is not valid UTF-8 (the JSON output must name it); choose a UTF-8 path"),
        ));
    }
    Ok(())
}
