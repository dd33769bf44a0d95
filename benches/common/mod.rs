//! Helpers shared by the benchmarks.

use std::process::Command;

/// Runs a comparison script (`command`: the interpreter, the script and its
/// arguments) and gives back what it printed. The comparison is optional:
/// a failed run or a missing interpreter is said on stderr and gives `None`.
pub fn comparison(mut command: Command) -> Option<String> {
    match command.output() {
        Ok(out) if out.status.success() => Some(String::from_utf8_lossy(&out.stdout).into_owned()),
        Ok(out) => {
            eprintln!(
                "numpy comparison failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            None
        }
        Err(e) => {
            eprintln!("numpy comparison skipped: cannot run python3: {e}");
            None
        }
    }
}
