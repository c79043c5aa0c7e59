//! The `texmap` command line (see `texmap --help`).

fn main() -> std::process::ExitCode {
    texmap::cli::main()
}
