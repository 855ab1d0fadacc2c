//! The `exoplan` command line with exoplan's own backends.

fn main() -> std::process::ExitCode {
    exoplan::cli::main(&exoplan::Registry::with_builtins())
}
