//! The architecture holds as drawn: no crate's module graph has a circle (no module imports
//! one that imports it back, directly or through others; edges are read from the source:
//! every `crate::name` path, in `use` lists too, outside comments, from the module's file
//! or folder), and the crates that run on the robot depend on no simulator, study or
//! plotting crate (read from `cargo metadata`).

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The top-level module of a file under `src/`, `None` for the crate root and the binary.
fn module_of(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?.to_owned();
    let name = first.strip_suffix(".rs").unwrap_or(&first).to_owned();
    (name != "lib" && name != "main").then_some(name)
}

/// The text without `//` comments (a `//` right after a `:` is a URL in a string).
fn code_without_comments(text: &str) -> String {
    text.lines()
        .map(|l| {
            let cut = l
                .match_indices("//")
                .map(|(i, _)| i)
                .find(|&i| i == 0 || l.as_bytes()[i - 1] != b':');
            cut.map_or(l, |i| &l[..i])
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules `code` names through `crate::`: `crate::a::..` and `crate::{a, b::c}`.
fn referenced(code: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (at, _) in code.match_indices("crate::") {
        let rest = &code[at + "crate::".len()..];
        let names: Vec<String> = if let Some(group) = rest.strip_prefix('{') {
            // The group's top-level items: commas outside nested braces.
            let (mut depth, mut items, mut item) = (0usize, Vec::new(), String::new());
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => items.push(std::mem::take(&mut item)),
                    _ => item.push(c),
                }
            }
            items.push(item);
            items
                .iter()
                .map(|s| s.trim().split("::").next().unwrap_or("").to_owned())
                .collect()
        } else {
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(rest.len());
            vec![rest[..end].to_owned()]
        };
        out.extend(names.into_iter().filter(|n| modules.contains(n)));
    }
    out
}

fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn graph(krate: &str) -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(krate).join("src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let modules: BTreeSet<String> = all
        .iter()
        .filter_map(|p| module_of(p.strip_prefix(&src).unwrap()))
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in &all {
        let Some(m) = module_of(path.strip_prefix(&src).unwrap()) else {
            continue;
        };
        let code = code_without_comments(&std::fs::read_to_string(path).unwrap());
        let mut uses = referenced(&code, &modules);
        uses.remove(&m);
        graph.entry(m).or_default().extend(uses);
    }
    graph
}

/// A circle through `from`, if there is one (depth-first search).
fn circle(graph: &BTreeMap<String, BTreeSet<String>>, from: &str) -> Option<Vec<String>> {
    fn walk(
        graph: &BTreeMap<String, BTreeSet<String>>,
        target: &str,
        at: &str,
        path: &mut Vec<String>,
        seen: &mut BTreeSet<String>,
    ) -> bool {
        for next in graph.get(at).into_iter().flatten() {
            path.push(next.clone());
            if next == target || (seen.insert(next.clone()) && walk(graph, target, next, path, seen)) {
                return true;
            }
            path.pop();
        }
        false
    }
    let mut path = vec![from.to_owned()];
    walk(graph, from, from, &mut path, &mut BTreeSet::new()).then_some(path)
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    // The reader sees each graph when it fails; it has every module that has a file.
    for (krate, some) in [
        (".", ["cli", "registry", "profile"]),
        ("robot", ["config", "node", "pid"]),
        ("world", ["walk", "sim", "study"]),
        ("gait", ["pipeline", "choose", "footsteps"]),
    ] {
        let graph = graph(krate);
        for m in some {
            assert!(graph.contains_key(m), "no module {m} in {krate}: {graph:?}");
        }
        for m in graph.keys() {
            if let Some(c) = circle(&graph, m) {
                panic!("module circle in {krate}: {}; graph: {graph:#?}", c.join(" -> "));
            }
        }
    }
}

/// Every package `package` depends on, directly or not, through normal dependencies
/// (what ships with it; dev-dependencies are the tests'), by name, as `cargo tree` sees
/// them for this machine's target.
fn shipped_with(package: &str) -> BTreeSet<String> {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-e",
            "normal",
            "--prefix",
            "none",
            "-f",
            "{p}",
            "-p",
            package,
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect()
}

#[test]
fn what_runs_on_the_robot_depends_on_no_simulator_study_or_plotting() {
    let never = ["world", "plotters", "rayon", "indicatif", "exoplan"];
    for package in [
        "robot",
        "gait",
        "perception",
        "controller",
        "planner-api",
        "lcm-transport",
    ] {
        let deps = shipped_with(package);
        for n in never {
            assert!(!deps.contains(n), "{package} ships with {n}: {deps:?}");
        }
    }
    // The reader sees the edges it must: the robot's crate ships with the gait and LCM.
    let robot = shipped_with("robot");
    for n in ["gait", "perception", "lcm-transport", "controller"] {
        assert!(robot.contains(n), "robot without {n}: {robot:?}");
    }
    assert!(shipped_with("world").contains("plotters"));
}

/// The reader itself finds a circle and the grouped form of `use`.
#[test]
fn the_reader_sees_edges_and_circles() {
    let modules: BTreeSet<String> = ["a", "b", "c"].map(String::from).into();
    let code = "use crate::{a::{X, Y}, b};\n// crate::c in a comment\nlet u = \"udpm://x\"; crate::a::g()";
    assert_eq!(
        referenced(&code_without_comments(code), &modules),
        ["a", "b"].map(String::from).into()
    );
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    assert_eq!(circle(&g, "a"), None);
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(circle(&g, "a").unwrap(), ["a", "b", "c", "a"]);
}
