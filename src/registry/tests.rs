use super::*;
use robot::config::{Config, DEFAULT_BACKEND};

fn planner(text: &str) -> PlannerConfig {
    Config::from_toml(text, "t.toml").unwrap().planner
}

#[test]
fn every_builtin_builds_and_an_unknown_name_lists_the_registered() {
    let r = Registry::with_builtins();
    assert_eq!(
        r.names(),
        [
            "random",
            "nelder-mead",
            "particle-swarm",
            "qp",
            "qp-bezier",
            "qp-cubic",
            "qp-thesis"
        ]
    );
    for name in r.names() {
        assert_eq!(
            r.build_named(name, &PlannerConfig::default()).unwrap().name(),
            name
        );
    }
    assert_eq!(
        r.build(&PlannerConfig::default()).unwrap().name(),
        DEFAULT_BACKEND
    );
    let err = r
        .build_named("rrt-star", &PlannerConfig::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("`rrt-star`")
            && err.contains("random, nelder-mead, particle-swarm, qp, qp-bezier, qp-cubic, qp-thesis"),
        "{err}"
    );
    let err = r
        .check(&planner("[planner]\nbackend = \"rrt\"\n"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`rrt`") && err.contains("registered backends"),
        "{err}"
    );
}

#[test]
fn a_backend_reads_its_own_section_with_its_own_type() {
    let r = Registry::with_builtins();
    // A value its builder refuses, a key its type does not have, a value of the wrong type:
    // each names the section, the backend and the key.
    for (text, says) in [
        ("[planner.qp]\ndegree = 2\n", "degree"),
        ("[planner.qp]\ndegre = 10\n", "degre"),
        ("[planner.qp]\ndegree = \"ten\"\n", "ten"),
        (
            "[planner]\nbackend = \"random\"\n[planner.random]\nmethod = \"nelder-mead\"\n",
            "method",
        ),
    ] {
        let err = r.check(&planner(text)).unwrap_err().to_string();
        assert!(err.contains("[planner.") && err.contains(says), "{text}: {err}");
    }
    // A typo in the section of a backend that is not selected is caught all the same.
    let err = r
        .check(&planner(
            "[planner]\nbackend = \"qp\"\n[planner.random]\nsede = 3\n",
        ))
        .unwrap_err()
        .to_string();
    assert!(err.contains("[planner.random]") && err.contains("sede"), "{err}");
    // A key of [planner] that is no section, and a section nobody reads.
    for text in ["[planner]\nbackent = \"qp\"\n", "[planner.rrt]\nx = 1\n"] {
        let err = r.check(&planner(text)).unwrap_err().to_string();
        assert!(
            err.contains("neither `backend`") && err.contains("qp, qp-thesis, random"),
            "{err}"
        );
    }
    // The settings reach the backend: three backends share [planner.random].
    let p = planner("[planner]\nbackend = \"nelder-mead\"\n[planner.random]\nseed = 5\n");
    r.check(&p).unwrap();
    assert_eq!(r.build(&p).unwrap().name(), "nelder-mead");
}

#[test]
fn a_name_is_registered_once() {
    let mut r = Registry::with_builtins();
    let again = Backend::new("qp", "again", |c: backend_qp::Config| {
        backend_qp::QpPlanner::new(c).map(boxed)
    });
    let err = r.register(again).unwrap_err().to_string();
    assert!(err.contains("`qp`") && err.contains("already"), "{err}");
}

#[test]
fn the_documented_default_is_the_default() {
    let r = Registry::with_builtins();
    let parsed = Config::from_toml(&r.default_toml(), "default").unwrap();
    r.check(&parsed.planner).unwrap();
    assert_eq!(parsed.planner.backend, DEFAULT_BACKEND);
    for b in r.backends() {
        assert_eq!(
            parsed.planner.sections.get(b.section_name()),
            Some(&toml::Value::Table(b.defaults().clone())),
            "[planner.{}] as documented is not its default",
            b.section_name()
        );
    }
    let without_sections = Config {
        planner: PlannerConfig::default(),
        ..parsed
    };
    assert_eq!(without_sections, Config::default());
}

fn check_table(path: &str, table: &toml::Table, lines: &[&str]) {
    let header = format!("[{path}]");
    let start = lines
        .iter()
        .position(|l| *l == header)
        .unwrap_or_else(|| panic!("section {header} missing"));
    for (key, value) in table {
        if let toml::Value::Table(sub) = value {
            check_table(&format!("{path}.{key}"), sub, lines);
            continue;
        }
        let at = lines[start..]
            .iter()
            .position(|l| l.starts_with(&format!("{key} =")))
            .map(|i| i + start)
            .unwrap_or_else(|| panic!("key {path}.{key} missing from the template"));
        assert!(lines[at - 1].starts_with('#'), "key {path}.{key} has no comment");
    }
}

/// Every key of the serialized default, the registered backends' sections included,
/// appears in the printed default under its section, preceded by a comment.
#[test]
fn every_key_is_documented() {
    let r = Registry::with_builtins();
    let text = r.default_toml();
    let lines: Vec<&str> = text.lines().collect();
    let toml::Value::Table(mut sections) = toml::Value::try_from(Config::default()).unwrap() else {
        panic!("not a table")
    };
    let Some(toml::Value::Table(planner)) = sections.get_mut("planner") else {
        panic!("no [planner]")
    };
    for b in r.backends() {
        planner.insert(
            b.section_name().to_owned(),
            toml::Value::Table(b.defaults().clone()),
        );
    }
    for (section, body) in &sections {
        let toml::Value::Table(t) = body else {
            panic!("{section} is not a table")
        };
        check_table(section, t, &lines);
    }
    // The backends are listed where `backend` is chosen.
    for name in r.names() {
        assert!(text.contains(&format!("#   {name}: ")), "{name} is not listed");
    }
}

/// A backend registered without documentation prints its defaults, which parse back.
#[test]
fn an_undocumented_section_prints_its_defaults() {
    let mut r = Registry::new();
    r.register(Backend::new("qp2", "a second qp", |c: backend_qp::Config| {
        backend_qp::QpPlanner::new(c).map(boxed)
    }))
    .unwrap();
    let parsed = Config::from_toml(&r.default_toml(), "default").unwrap();
    assert_eq!(
        parsed.planner.sections.get("qp2"),
        Some(&toml::Value::Table(r.backends()[0].defaults().clone()))
    );
}
