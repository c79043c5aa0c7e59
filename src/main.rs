//! The `texmap` command line (see `texmap --help`): the subcommands (`cli`), the demo figures
//! (`demo`) and the benchmarks (`bench`), over the `texmap` library.

// The binary's modules name the library's as `crate::gpu`, `crate::reference`, ... through this
// import, as they did when they lived in the library.
#[allow(unused_imports)]
use texmap::*;

mod bench;
mod cli;
mod demo;

fn main() -> std::process::ExitCode {
    cli::main()
}
