//! The documentation holds: every `exoplan` command in the README and `docs/` names a
//! subcommand the CLI has and only flags that subcommand takes (as written, or through
//! `cargo run -- ...`); every path they name in code exists, and every local link; the
//! command-line and configuration references are what the program generates.
//!
//! Regenerate the references with `EXOPLAN_BLESS=1 cargo test --test docs`.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The README, the crates' READMEs and every Markdown file under `docs/`, with their text.
fn documents() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "md") {
                out.push(p);
            }
        }
    }
    let mut files = vec![root().join("README.md")];
    for e in std::fs::read_dir(root()).unwrap() {
        let readme = e.unwrap().path().join("README.md");
        if readme.exists() {
            files.push(readme);
        }
    }
    walk(&root().join("docs"), &mut files);
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// The code of a Markdown text: every line of its fenced blocks (`toml`, `json` and `rust`
/// blocks left out) and every inline code span, with the line it is on.
fn code(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fence: Option<bool> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(info) = trimmed.strip_prefix("```") {
            fence = match fence {
                Some(_) => None,
                None => Some(!["toml", "json", "rust"].contains(&info.trim())),
            };
            continue;
        }
        match fence {
            Some(true) => out.push((i + 1, line.to_owned())),
            Some(false) => {}
            None => {
                let mut parts = line.split('`');
                parts.next();
                while let (Some(span), Some(_)) = (parts.next(), parts.next()) {
                    out.push((i + 1, span.to_owned()));
                }
            }
        }
    }
    out
}

/// The `exoplan` invocations in a line of code: the words after `exoplan` (or a path to
/// it, `./target/release/exoplan`), or after the `--` of `cargo run ... --`, up to the end
/// of the command (`|`, `&`, `;`, `#`, `>`).
fn invocations(line: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for command in line.split(['|', ';', '&', '#', '>', '(', ')']) {
        let words: Vec<&str> = command.split_whitespace().collect();
        let args = match words
            .iter()
            .position(|w| *w == "exoplan" || w.ends_with("/exoplan"))
        {
            Some(at) => Some(&words[at + 1..]),
            None if words.first() == Some(&"cargo") && words.get(1) == Some(&"run") => {
                words.iter().position(|w| *w == "--").map(|at| &words[at + 1..])
            }
            None => None,
        };
        if let Some(args) = args {
            out.push(args.iter().map(|w| (*w).to_owned()).collect());
        }
    }
    out
}

/// Why `args` (after `exoplan`) is not a command the CLI takes, if it is not.
fn refused(cli: &clap::Command, args: &[String]) -> Option<String> {
    let first = args.first()?;
    if first.starts_with('-') {
        let known = ["--help", "-h", "--version", "-V"];
        return (!known.contains(&first.as_str())).then(|| format!("no global flag {first}"));
    }
    // A word in prose after `exoplan` that is no subcommand shape (`exoplan's`).
    if !first.chars().all(|c| c.is_ascii_lowercase() || c == '-') {
        return None;
    }
    let Some(mut sub) = cli.find_subcommand(first) else {
        return Some(format!("no subcommand `{first}`"));
    };
    // A nested subcommand (`bench merge`): its own flags.
    let mut first = first.clone();
    let mut rest = &args[1..];
    while let Some(nested) = rest.first().and_then(|w| sub.find_subcommand(w)) {
        first = format!("{first} {}", nested.get_name());
        sub = nested;
        rest = &rest[1..];
    }
    for word in rest {
        let Some(flag) = word.strip_prefix("--") else {
            continue;
        };
        if flag.is_empty() {
            break;
        }
        let flag = flag.split('=').next().unwrap_or(flag);
        let known = flag == "help" || sub.get_arguments().any(|a| a.get_long() == Some(flag));
        if !known {
            return Some(format!("`exoplan {first}` has no flag --{flag}"));
        }
    }
    None
}

/// Whether `token` is a path into the repository (or the shared folder beside it): its
/// first component is one of the repository's entries that git keeps (not an output
/// folder `.gitignore` names).
fn is_repo_path(token: &str) -> bool {
    let token = token.strip_prefix("./").unwrap_or(token);
    let ignored: Vec<String> = std::fs::read_to_string(root().join(".gitignore"))
        .unwrap()
        .lines()
        .map(|l| l.trim_matches(|c| c == '/' || c == '*').to_owned())
        .filter(|l| !l.is_empty())
        .collect();
    let first = token.split('/').next().unwrap_or("");
    token.contains('/')
        && !first.is_empty()
        && !token.contains("://")
        && !token.contains('$')
        && (first == ".."
            || (root().join(first).exists() && !ignored.iter().any(|i| first.starts_with(i.as_str()))))
}

#[test]
fn every_command_in_the_docs_is_one_the_cli_takes() {
    let cli = exoplan::cli::command();
    let mut bad = Vec::new();
    let mut seen = 0;
    for (file, text) in documents() {
        for (line, code) in code(&text) {
            for args in invocations(&code) {
                seen += 1;
                if let Some(why) = refused(&cli, &args) {
                    bad.push(format!("{}:{line}: {why} (`{code}`)", file.display()));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert!(seen > 30, "only {seen} commands found in the docs");
}

#[test]
fn every_path_and_link_in_the_docs_exists() {
    let mut bad = Vec::new();
    let mut seen = 0;
    for (file, text) in documents() {
        let dir = file.parent().unwrap();
        for (line, code) in code(&text) {
            for token in code.split_whitespace() {
                let token = token
                    .trim_start_matches(|c: char| "\"'(`".contains(c))
                    .trim_end_matches(|c: char| ",.:;\"'()`".contains(c));
                if !is_repo_path(token) {
                    continue;
                }
                seen += 1;
                // A glob stands for the folder it is in.
                let path = match token.find('*') {
                    Some(at) => &token[..token[..at].rfind('/').unwrap_or(0)],
                    None => token,
                };
                if !root().join(path).exists() {
                    bad.push(format!("{}:{line}: no {token}", file.display()));
                }
            }
        }
        for (i, l) in text.lines().enumerate() {
            for target in l.split("](").skip(1).filter_map(|r| r.split(')').next()) {
                let target = target.split('#').next().unwrap_or("");
                if target.is_empty() || target.contains("://") {
                    continue;
                }
                seen += 1;
                if !dir.join(target).exists() {
                    bad.push(format!("{}:{}: no link target {target}", file.display(), i + 1));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert!(seen > 30, "only {seen} paths and links found");
}

/// The command-line reference, from the CLI's own definition.
fn cli_reference() -> String {
    let cli = exoplan::cli::command();
    let mut out = String::from(
        "# Command line\n\nGenerated from the CLI's definition (`EXOPLAN_BLESS=1 cargo test --test docs`).\n\n",
    );
    out.push_str("| command | what it does |\n|---|---|\n");
    for sub in cli.get_subcommands() {
        let about = sub.get_about().map(|a| a.to_string()).unwrap_or_default();
        out.push_str(&format!(
            "| [`exoplan {}`](#exoplan-{}) | {about} |\n",
            sub.get_name(),
            sub.get_name()
        ));
    }
    for sub in cli.get_subcommands() {
        section(&mut out, sub.get_name(), sub);
        for nested in sub.get_subcommands() {
            section(
                &mut out,
                &format!("{} {}", sub.get_name(), nested.get_name()),
                nested,
            );
        }
    }
    out
}

/// One command's section of the reference: its about, its arguments and flags.
fn section(out: &mut String, name: &str, sub: &clap::Command) {
    out.push_str(&format!("\n## exoplan {name}\n\n"));
    if let Some(about) = sub.get_long_about().or(sub.get_about()) {
        out.push_str(&format!("{about}\n\n"));
    }
    if sub
        .get_arguments()
        .any(|a| a.get_long().is_some() || a.is_positional())
    {
        out.push_str("| flag | meaning | default |\n|---|---|---|\n");
    }
    for arg in sub.get_arguments().filter(|a| a.get_long().is_some()) {
        let long = arg.get_long().unwrap_or_default();
        let value = match arg.get_action().takes_values() {
            true => format!(
                " {}",
                arg.get_value_names()
                    .and_then(|v| v.first())
                    .map_or("VALUE".to_owned(), |v| v.to_string())
            ),
            false => String::new(),
        };
        let help = arg
            .get_help()
            .map(|h| h.to_string().replace('|', "\\|").replace('\n', " "))
            .unwrap_or_default();
        let values: Vec<String> = arg
            .get_possible_values()
            .iter()
            .filter(|v| !v.is_hide_set())
            .map(|v| format!("`{}`", v.get_name()))
            .collect();
        let help = match values.is_empty() || value.is_empty() {
            true => help,
            false => format!("{help} ({})", values.join(", ")),
        };
        let default: Vec<String> = arg
            .get_default_values()
            .iter()
            .map(|d| d.to_string_lossy().into_owned())
            .collect();
        let default = match default.is_empty() {
            true => String::new(),
            false => format!("`{}`", default.join(",")),
        };
        out.push_str(&format!("| `--{long}{value}` | {help} | {default} |\n"));
    }
    for arg in sub.get_positionals() {
        let value = arg
            .get_value_names()
            .and_then(|v| v.first())
            .map_or_else(|| arg.get_id().to_string().to_uppercase(), |v| v.to_string());
        let help = arg
            .get_help()
            .map(|h| h.to_string().replace('|', "\\|"))
            .unwrap_or_default();
        out.push_str(&format!("| `{value}...` | {help} |  |\n"));
    }
    if sub.has_subcommands() {
        let names: Vec<String> = sub
            .get_subcommands()
            .map(|n| {
                format!(
                    "[`{0} {1}`](#exoplan-{0}-{1})",
                    name.replace(' ', "-"),
                    n.get_name()
                )
            })
            .collect();
        out.push_str(&format!("\nSubcommands: {}.\n", names.join(", ")));
    }
}

/// The file `rel` holds `want`, or is written with it under `EXOPLAN_BLESS`.
fn generated(rel: &str, want: &str) {
    let path = root().join(rel);
    if std::env::var_os("EXOPLAN_BLESS").is_some() {
        std::fs::write(&path, want).unwrap();
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "{rel} is not what the program generates: regenerate it with `EXOPLAN_BLESS=1 cargo test --test docs`"
    );
}

#[test]
fn the_references_are_what_the_program_generates() {
    generated("docs/reference/cli.md", &cli_reference());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_exoplan"))
        .args(["config", "--print-default", "--markdown"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    generated(
        "docs/reference/configuration.md",
        &String::from_utf8(out.stdout).unwrap(),
    );
}

/// The checks themselves: a renamed flag, an unknown subcommand and a missing path are
/// caught; prose and other programs are not taken for commands.
#[test]
fn the_checks_catch_what_they_must() {
    let cli = exoplan::cli::command();
    let words = |s: &str| invocations(s);
    assert!(refused(&cli, &words("exoplan walk --scenario x --footsteps greedy")[0]).is_none());
    assert!(
        refused(&cli, &words("exoplan walk --scenery x")[0])
            .unwrap()
            .contains("--scenery")
    );
    assert!(
        refused(&cli, &words("exoplan stroll")[0])
            .unwrap()
            .contains("stroll")
    );
    let run = words("cargo run --release -- bench --suite thesis --jobs 2");
    assert!(refused(&cli, &run[0]).is_none());
    assert!(refused(&cli, &words("cargo run --release -- bench --job 2")[0]).is_some());
    let built = words("./target/release/exoplan profile --cloud c.pcd --rounds 100");
    assert!(refused(&cli, &built[0]).unwrap().contains("--rounds"));
    assert!(words("lcm-gen -x --cpp-hpath include").is_empty());
    assert!(is_repo_path("scenarios/thesis-a.toml") && !is_repo_path("udpm://239.255.76.67:7667"));
    assert!(!is_repo_path("exoplan-out/walk.svg") && !is_repo_path("target/release/exoplan"));
    // A build output is no repository path however it is spelt (a fresh clone has none).
    assert!(!is_repo_path("./target/release/exoplan") && is_repo_path("./scenarios/thesis-a.toml"));
    assert!(!is_repo_path("/tmp/fresh"));
    assert!(!root().join("scenarios/thesis-z.toml").exists());
}
