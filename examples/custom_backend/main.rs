//! A lab's own exoplan: the whole command line with one more backend, `valor` (see
//! `valor.rs`), registered through the public registry. Everything else — config files,
//! `plan`, `bench`, `node` — is exoplan's, unmodified:
//!
//! ```text
//! cargo run --example custom_backend -- plan --scenario scenarios/thesis-a.toml --backend valor
//! cargo run --example custom_backend -- bench --suite thesis --backends valor,qp,random
//! ```

mod valor;

use std::process::ExitCode;

fn main() -> ExitCode {
    let mut registry = exoplan::Registry::with_builtins();
    if let Err(e) = registry.register(valor::backend()) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    exoplan::cli::main(&registry)
}
