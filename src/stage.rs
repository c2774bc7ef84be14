//! The stage convention every binary follows (unwrap, precompute, synth, render, inspect):
//!
//! - `<stage>/cli.rs` holds the clap struct and turns it into the stage's options (user-fixable
//!   problems with the arguments are input errors, exit status 2);
//! - the library's `run(&options, &dyn Progress) -> Result<Outcome>` knows nothing of clap or
//!   terminals: what it has to tell the user goes through a [`Progress`] (the binaries pass
//!   [`crate::cli::Terminal`], a library caller its own or [`Silent`]);
//! - the outcome is plain data; [`Outcome::json`] is the one JSON line the binary prints;
//! - [`crate::cli::run`] prints that line, or `<binary>: <error>` on stderr with exit status 2
//!   for input errors and 1 with "internal error" for ours (panics included).

/// What a stage's run returns: `json()` is the binary's stdout line.
pub trait Outcome {
    fn json(&self) -> serde_json::Value;
}

impl Outcome for serde_json::Value {
    fn json(&self) -> serde_json::Value {
        self.clone()
    }
}

/// What a run reports while it works (every method defaults to doing nothing), in the manner of
/// texture-synthesis's `GeneratorProgress`: status lines, and the steps of its main loop.
pub trait Progress: Sync {
    /// A status line for the user, whole (the binaries print it on stderr as it is).
    fn note(&self, _line: &str) {}
    /// A loop of `total` steps starts (or resumes) at step `position`.
    fn start(&self, _total: u64, _position: u64) {}
    /// The loop reached step `position`; `message` says how it goes (the loss, the scale).
    fn step(&self, _position: u64, _message: &str) {}
    /// The loop is over.
    fn finish(&self) {}
}

/// Reports nothing.
pub struct Silent;

impl Progress for Silent {}
