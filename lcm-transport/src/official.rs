//! Test support (feature `official-lcm`): the official LCM 1.5.3 toolkit from PyPI in a
//! venv, Python types of our schemas made by its lcm-gen, and private network namespaces
//! for udpm traffic. Used by the interop and end-to-end tests and the udpm benchmark.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// How long preparing the toolkit (a venv, `pip install` from PyPI) may take.
pub const TOOLKIT_TIMEOUT: Duration = Duration::from_secs(600);

/// How long the inner half of a namespace test may run.
pub const INNER_TEST_TIMEOUT: Duration = Duration::from_secs(600);

/// Runs `cmd` to completion like [`Command::output`], in a process group of its own;
/// when it has not exited within `timeout`, the whole group (its children too) is killed
/// and the call fails with `TimedOut`, naming the command and quoting the end of what it
/// printed.
pub fn output_within(cmd: &mut Command, timeout: Duration) -> std::io::Result<Output> {
    use std::os::unix::process::CommandExt;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()?;
    fn drain(pipe: Option<impl Read + Send + 'static>) -> std::sync::mpsc::Receiver<Vec<u8>> {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut bytes);
            }
            let _ = tx.send(bytes);
        });
        rx
    }
    let (stdout, stderr) = (drain(child.stdout.take()), drain(child.stderr.take()));
    // The pipes close once the group is gone; a process that left the group could keep
    // them open, so their reading is bounded too.
    let collect = |rx: &std::sync::mpsc::Receiver<Vec<u8>>| {
        rx.recv_timeout(Duration::from_secs(10)).unwrap_or_default()
    };
    let kill_group = |child: &mut Child| {
        let _ = Command::new("kill")
            .args(["-KILL", "--", &format!("-{}", child.id())])
            .stderr(Stdio::null())
            .status();
        let _ = child.kill();
        let _ = child.wait();
    };
    let deadline = Instant::now() + timeout;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) => {}
            Err(e) => {
                kill_group(&mut child);
                return Err(e);
            }
        }
        if Instant::now() >= deadline {
            kill_group(&mut child);
            let text = [collect(&stdout), collect(&stderr)].concat();
            let text = String::from_utf8_lossy(&text);
            let tail: String = text
                .chars()
                .rev()
                .take(4000)
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect();
            return Err(std::io::Error::new(
                std::io::ErrorKind::TimedOut,
                format!(
                    "{cmd:?} was still running after {timeout:?} and was killed with its group; it printed:\n{tail}"
                ),
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Ok(Output {
        status,
        stdout: collect(&stdout),
        stderr: collect(&stderr),
    })
}

/// The official LCM release the tests compare against.
pub const LCM_VERSION: &str = "1.5.3";

/// A venv with `lcm==1.5.3` and the lcm-gen Python types of `lcm-types/lcm`.
#[derive(Debug, Clone)]
pub struct Toolkit {
    /// The venv's Python.
    pub python: PathBuf,
    /// The native executables (lcm-gen, lcm-logger, lcm-logplayer, lcm-example, ...). The
    /// venv's `bin` holds Python wrappers that run them as children, which would outlive
    /// a killed wrapper; the tests run these directly.
    pub bin: PathBuf,
    /// Where the generated Python package `exo` lives (for `PYTHONPATH`).
    pub pytypes: PathBuf,
}

/// What failed while preparing the toolkit.
#[derive(Debug, thiserror::Error)]
#[error("preparing the official LCM toolkit: {0}")]
pub struct ToolkitError(String);

fn run(cmd: &mut Command, what: &str) -> Result<(), ToolkitError> {
    let out = output_within(cmd.stdin(Stdio::null()), TOOLKIT_TIMEOUT)
        .map_err(|e| ToolkitError(format!("{what}: {e}")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(ToolkitError(format!(
            "{what} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        )))
    }
}

impl Toolkit {
    /// Makes (or reuses) the venv under `dir` and generates the Python types of the
    /// schemas in `schemas` (a directory of `.lcm` files).
    pub fn ensure(dir: &Path, schemas: &Path) -> Result<Self, ToolkitError> {
        let venv = dir.join("venv");
        let python = venv.join("bin/python");
        if !venv.join("bin/lcm-gen").exists() {
            run(
                Command::new("python3").args(["-m", "venv"]).arg(&venv),
                "python3 -m venv",
            )?;
            run(
                Command::new(&python).args([
                    "-m",
                    "pip",
                    "install",
                    "--quiet",
                    "--disable-pip-version-check",
                    &format!("lcm=={LCM_VERSION}"),
                ]),
                "pip install lcm",
            )?;
        }
        let out = output_within(
            Command::new(&python)
                .args(["-c", "import lcm, os; print(os.path.realpath(os.path.join(os.path.dirname(lcm.__file__), '..', 'bin')))"]),
            TOOLKIT_TIMEOUT,
        )
        .map_err(|e| ToolkitError(format!("locating the LCM executables: {e}")))?;
        let bin = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
        if !bin.join("lcm-logger").exists() {
            return Err(ToolkitError(format!("no lcm-logger in {}", bin.display())));
        }
        let pytypes = dir.join("py");
        std::fs::create_dir_all(&pytypes).map_err(|e| ToolkitError(format!("{}: {e}", pytypes.display())))?;
        let mut files: Vec<PathBuf> = std::fs::read_dir(schemas)
            .map_err(|e| ToolkitError(format!("{}: {e}", schemas.display())))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
            .collect();
        files.sort();
        run(
            Command::new(bin.join("lcm-gen"))
                .arg("-p")
                .arg("--ppath")
                .arg(&pytypes)
                .args(&files),
            "lcm-gen -p",
        )?;
        Ok(Self { python, bin, pytypes })
    }

    /// A Python process running `code` with the generated types importable, stdout piped.
    pub fn python(&self, code: &str) -> std::io::Result<Peer> {
        Command::new(&self.python)
            .args(["-u", "-c", code])
            .env("PYTHONPATH", &self.pytypes)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map(Peer)
    }

    /// The environment variables [`Toolkit::from_env`] reads back inside a namespace.
    pub fn env(&self) -> [(&'static str, PathBuf); 3] {
        [
            ("EXO_LCM_PYTHON", self.python.clone()),
            ("EXO_LCM_BIN", self.bin.clone()),
            ("EXO_LCM_PYTYPES", self.pytypes.clone()),
        ]
    }

    /// The toolkit passed down by [`Toolkit::env`], if any.
    pub fn from_env() -> Option<Self> {
        let get = |k: &str| std::env::var_os(k).map(PathBuf::from);
        Some(Self {
            python: get("EXO_LCM_PYTHON")?,
            bin: get("EXO_LCM_BIN")?,
            pytypes: get("EXO_LCM_PYTYPES")?,
        })
    }
}

/// A child process killed when dropped, however the test ends.
#[derive(Debug)]
pub struct Peer(pub Child);

impl Peer {
    /// Its stdout, line by line on a channel, so every wait on it can be bounded with
    /// `recv_timeout`; an error when its stdout was not piped or was taken already.
    pub fn stdout_lines(&mut self) -> std::io::Result<std::sync::mpsc::Receiver<String>> {
        use std::io::BufRead;
        let out = self.0.stdout.take().ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "the peer's stdout is not piped or already taken",
            )
        })?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Ok(rx)
    }
}

/// The next line of a peer within `timeout`, which must be `want`.
///
/// # Panics
/// When no line comes in time or another comes.
pub fn expect_line_within(rx: &std::sync::mpsc::Receiver<String>, want: &str, timeout: Duration) {
    let got = rx
        .recv_timeout(timeout)
        .unwrap_or_else(|_| panic!("the peer did not say `{want}` within {timeout:?}"));
    assert_eq!(got, want);
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The shell prelude that makes a fresh namespace's loopback carry multicast.
pub const NETNS_SETUP: &str =
    "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo";

/// Set (to `1`) in the environment of what [`in_netns`] runs.
pub const NETNS_MARK: &str = "EXO_IN_NETNS";

/// Panics unless running inside a namespace made by [`in_netns`]: the inner half of a
/// network test, run by hand or matched by a filter, must not send on the host network.
pub fn assert_in_netns() {
    assert!(
        std::env::var_os(NETNS_MARK).is_some(),
        "this test sends multicast: it runs only inside the network namespace its outer test makes"
    );
}

/// Runs `program args` inside a new network namespace (`unshare -n`) whose loopback
/// carries multicast; no packet can leave it. It is killed after [`INNER_TEST_TIMEOUT`].
pub fn in_netns(program: &Path, args: &[&str], env: &[(&str, PathBuf)]) -> std::io::Result<Output> {
    in_netns_within(program, args, env, INNER_TEST_TIMEOUT)
}

/// [`in_netns`], killed after `timeout`.
pub fn in_netns_within(
    program: &Path,
    args: &[&str],
    env: &[(&str, PathBuf)],
    timeout: Duration,
) -> std::io::Result<Output> {
    let quoted: Vec<String> = std::iter::once(program.display().to_string())
        .chain(args.iter().map(|a| (*a).to_owned()))
        .map(|a| format!("'{}'", a.replace('\'', r"'\''")))
        .collect();
    let script = format!("{NETNS_SETUP} && exec {}", quoted.join(" "));
    let mut cmd = Command::new("unshare");
    cmd.args(["-n", "sh", "-c", &script])
        .stdin(Stdio::null())
        .env(NETNS_MARK, "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    output_within(&mut cmd, timeout)
}

/// Runs the ignored test `inner` of the current test binary inside a network namespace
/// and panics with its output unless it passed (killed after [`INNER_TEST_TIMEOUT`]).
pub fn run_inner_test(inner: &str, env: &[(&str, PathBuf)]) {
    run_inner_test_within(inner, env, INNER_TEST_TIMEOUT);
}

/// [`run_inner_test`], killed after `timeout`: for a test that runs longer by design.
pub fn run_inner_test_within(inner: &str, env: &[(&str, PathBuf)], timeout: Duration) {
    let exe = std::env::current_exe().unwrap_or_default();
    let out = in_netns_within(
        &exe,
        &[
            "--exact",
            inner,
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ],
        env,
        timeout,
    );
    let (ok, text) = match out {
        Ok(o) => (
            o.status.success(),
            format!(
                "{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            ),
        ),
        Err(e) => (false, format!("unshare: {e}")),
    };
    assert!(
        ok && text.contains("1 passed"),
        "{inner} in a network namespace failed:\n{text}"
    );
    // The figures the inner test printed (shown with --nocapture).
    for line in text.lines().filter_map(|l| l.find("FIGURE ").map(|i| &l[i..])) {
        println!("{line}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_within_returns_the_output_or_kills_the_whole_group() {
        let out = output_within(
            Command::new("sh").args(["-c", "echo hi; echo err >&2"]),
            Duration::from_secs(60),
        )
        .unwrap();
        assert_eq!(
            (out.stdout.as_slice(), out.stderr.as_slice()),
            (&b"hi\n"[..], &b"err\n"[..])
        );
        // A shell that leaves a child behind and never ends: both are killed.
        let dir = std::env::temp_dir().join(format!("exo-within-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pid_file = dir.join("pid");
        let script = format!(
            "sleep 300 & echo $! > {}; echo started; sleep 300",
            pid_file.display()
        );
        let e = output_within(
            Command::new("sh").args(["-c", &script]),
            Duration::from_millis(500),
        )
        .unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::TimedOut);
        assert!(e.to_string().contains("started"), "{e}");
        let pid = std::fs::read_to_string(&pid_file).unwrap();
        // Killed: gone, or a zombie nobody has reaped yet, within a bounded wait.
        let stat = PathBuf::from(format!("/proc/{}/stat", pid.trim()));
        let alive = || {
            std::fs::read_to_string(&stat).is_ok_and(|s| {
                s.rsplit(')')
                    .next()
                    .is_some_and(|rest| !rest.trim_start().starts_with('Z'))
            })
        };
        let deadline = Instant::now() + Duration::from_secs(10);
        while alive() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(!alive(), "the shell's child {} outlived it", pid.trim());
        std::fs::remove_dir_all(dir).unwrap();
    }
}
