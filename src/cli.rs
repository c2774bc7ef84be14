//! What every binary shares: turning a [`crate::Error`] into one line on stderr and the exit
//! status (2 for bad input, 1 for internal errors), catching panics so none reaches the user as
//! a backtrace, and printing the one JSON line on stdout.

use crate::error::Result;

/// Run a binary's body. On error print `<binary>: <error>` on stderr and exit 2 (bad input) or
/// 1 (internal). On success print the JSON value as one line on stdout.
pub fn run(binary: &str, body: impl FnOnce() -> Result<serde_json::Value> + std::panic::UnwindSafe) -> ! {
    let outcome = std::panic::catch_unwind(body);
    match outcome {
        Ok(Ok(json)) => {
            println!("{json}");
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
