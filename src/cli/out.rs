//! Standard output that can fail: every line the command line prints goes through [`write`]
//! (the `outln!` and `out!` macros, in scope in every module of `cli`), so a closed pipe
//! (`texmap info | head -1`) ends the command quietly and a full disk (`>/dev/full`) is an error
//! naming stdout, where `println!` would panic.

use std::io::Write;

/// Standard output was closed by its reader (EPIPE): the command stops without a message and
/// exits 141, as a Unix filter ended by SIGPIPE does when `head` has read enough.
#[derive(Debug, thiserror::Error)]
#[error("standard output was closed")]
pub struct StdoutClosed;

/// The error for a failed write to standard output: [`StdoutClosed`] for a broken pipe, else
/// the I/O error naming stdout.
pub fn stdout_error(e: std::io::Error) -> anyhow::Error {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        anyhow::Error::new(StdoutClosed)
    } else {
        anyhow::Error::new(e).context("cannot write to standard output")
    }
}

/// Writes `args` to standard output.
pub fn write(args: std::fmt::Arguments) -> anyhow::Result<()> {
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(stdout_error)
}

/// Writes `bytes` to standard output.
pub fn write_bytes(bytes: &[u8]) -> anyhow::Result<()> {
    std::io::stdout()
        .lock()
        .write_all(bytes)
        .map_err(stdout_error)
}

/// Flushes standard output (what a last `out!` without a newline left in the buffer).
pub fn flush() -> anyhow::Result<()> {
    std::io::stdout().lock().flush().map_err(stdout_error)
}

/// `print!` that returns `anyhow::Result<()>` (see [`write`]).
macro_rules! out {
    ($($t:tt)*) => {
        $crate::cli::out::write(format_args!($($t)*))
    };
}

/// `println!` that returns `anyhow::Result<()>` (see [`write`]).
macro_rules! outln {
    () => {
        $crate::cli::out::write(format_args!("\n"))
    };
    ($($t:tt)*) => {
        $crate::cli::out::write(format_args!("{}\n", format_args!($($t)*)))
    };
}
