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
