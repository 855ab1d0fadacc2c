//! Generates the Rust message types from the `.lcm` schemas: `lcm/*.lcm` (package `exo`)
//! and the test fixtures of the official LCM reference vectors.

#[path = "src/schema/mod.rs"]
#[allow(dead_code, unused_imports)]
mod schema;

use std::path::Path;

fn generate(dir: &str, out: &str) {
    println!("cargo::rerun-if-changed={dir}");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {dir}: {e}"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "lcm"))
        .collect();
    files.sort();
    let mut structs = Vec::new();
    for f in &files {
        println!("cargo::rerun-if-changed={}", f.display());
        let text = std::fs::read_to_string(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        structs.extend(schema::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display())));
    }
    let code = schema::generate(&structs);
    let dest = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join(out);
    std::fs::write(&dest, code).unwrap_or_else(|e| panic!("{}: {e}", dest.display()));
}

fn main() {
    generate("lcm", "exo.rs");
    generate("tests/fixtures", "rtest.rs");
}
