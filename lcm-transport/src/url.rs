//! LCM URLs as liblcm reads them: `provider://network?option=value&...`.
//!
//! - `udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152` — multicast (group, port,
//!   TTL, receive buffer);
//! - `file:///path/to/log?mode=r&speed=1&start_timestamp=0` — an event log, read
//!   (`r`, played back at `speed`, 0 = as fast as possible) or written (`w`, `a` to append);
//! - `memq://` — in-process delivery.
//!
//! An empty URL means [`DEFAULT_URL`]; [`Url::from_env`] reads `LCM_DEFAULT_URL` as liblcm
//! does. Unlike liblcm, an unknown option is an error rather than a warning: a typo in a
//! lab's configuration should not silently change the network.

use std::net::Ipv4Addr;
use std::path::PathBuf;

/// liblcm's default URL.
pub const DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";

/// The environment variable liblcm reads its default URL from.
pub const ENV_VAR: &str = "LCM_DEFAULT_URL";

/// A URL liblcm would not accept (or that names an unknown option).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad LCM URL `{url}`: {reason}")]
pub struct UrlError {
    /// The URL.
    pub url: String,
    /// What is wrong.
    pub reason: String,
}

/// A parsed `udpm://` URL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UdpmUrl {
    /// Multicast group.
    pub group: Ipv4Addr,
    /// Port.
    pub port: u16,
    /// Multicast TTL (0: this host only).
    pub ttl: u32,
    /// Receive buffer size, when asked for.
    pub recv_buf_size: Option<usize>,
}

impl UdpmUrl {
    /// liblcm's default, `udpm://239.255.76.67:7667?ttl=0`.
    pub const DEFAULT: UdpmUrl = UdpmUrl {
        group: Ipv4Addr::new(239, 255, 76, 67),
        port: 7667,
        ttl: 0,
        recv_buf_size: None,
    };

    /// Parses `udpm://GROUP:PORT?ttl=N&recv_buf_size=N` (both options optional).
    pub fn parse(url: &str) -> Result<Self, UrlError> {
        match Url::parse(url)? {
            Url::Udpm(u) => Ok(u),
            _ => Err(UrlError {
                url: url.to_owned(),
                reason: "not a udpm:// URL".to_owned(),
            }),
        }
    }
}

/// How a `file://` log is opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileMode {
    /// Play the log back to subscribers.
    Read,
    /// Write published messages to a new log (truncating).
    Write,
    /// Append published messages to a log.
    Append,
}

/// A parsed `file://` URL.
#[derive(Debug, Clone, PartialEq)]
pub struct FileUrl {
    /// The log file.
    pub path: PathBuf,
    /// Read, write or append.
    pub mode: FileMode,
    /// Playback speed multiplier (read mode); 0 plays as fast as possible.
    pub speed: f64,
    /// Events logged before this time (µs) are skipped (read mode).
    pub start_timestamp_us: i64,
}

/// A parsed LCM URL.
#[derive(Debug, Clone, PartialEq)]
pub enum Url {
    /// UDP multicast.
    Udpm(UdpmUrl),
    /// An event log.
    File(FileUrl),
    /// In-process queue.
    Memq,
}

impl Url {
    /// The URL in `LCM_DEFAULT_URL`, or [`DEFAULT_URL`] when it is unset or empty.
    pub fn from_env() -> Result<Self, UrlError> {
        match std::env::var(ENV_VAR) {
            Ok(s) if !s.trim().is_empty() => Self::parse(&s),
            _ => Self::parse(DEFAULT_URL),
        }
    }

    /// Parses a URL; the empty string is [`DEFAULT_URL`].
    pub fn parse(url: &str) -> Result<Self, UrlError> {
        let err = |reason: String| UrlError {
            url: url.to_owned(),
            reason,
        };
        let text = if url.trim().is_empty() {
            DEFAULT_URL
        } else {
            url.trim()
        };
        let (provider, rest) = text
            .split_once("://")
            .ok_or_else(|| err("expected provider://network?options".to_owned()))?;
        let (network, query) = rest.split_once('?').unwrap_or((rest, ""));
        let mut options = Vec::new();
        for kv in query.split('&').filter(|s| !s.is_empty()) {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| err(format!("option `{kv}` has no `=value`")))?;
            options.push((k, v));
        }
        let number = |k: &str, v: &str| err(format!("option `{k}`: `{v}` is not a valid number"));
        match provider {
            "udpm" => {
                let mut out = UdpmUrl::DEFAULT;
                if !network.is_empty() {
                    let (g, p) = network.split_once(':').unwrap_or((network, "7667"));
                    out.group = g
                        .parse()
                        .map_err(|_| err(format!("the group `{g}` is not an IPv4 address")))?;
                    out.port = p
                        .parse()
                        .map_err(|_| err(format!("the port `{p}` is not a number in 0..=65535")))?;
                    if !out.group.is_multicast() {
                        return Err(err(format!("{g} is not a multicast address (224.0.0.0/4)")));
                    }
                }
                for (k, v) in options {
                    match k {
                        "ttl" => out.ttl = v.parse().map_err(|_| number(k, v))?,
                        "recv_buf_size" => out.recv_buf_size = Some(v.parse().map_err(|_| number(k, v))?),
                        _ => return Err(err(format!("unknown udpm option `{k}` (ttl, recv_buf_size)"))),
                    }
                }
                Ok(Url::Udpm(out))
            }
            "file" => {
                if network.is_empty() {
                    return Err(err("a file:// URL needs a path".to_owned()));
                }
                let mut out = FileUrl {
                    path: PathBuf::from(network),
                    mode: FileMode::Read,
                    speed: 1.0,
                    start_timestamp_us: 0,
                };
                for (k, v) in options {
                    match k {
                        "mode" => {
                            out.mode = match v {
                                "r" => FileMode::Read,
                                "w" => FileMode::Write,
                                "a" => FileMode::Append,
                                _ => return Err(err(format!("mode `{v}` is not r, w or a"))),
                            }
                        }
                        "speed" => {
                            out.speed = v.parse().map_err(|_| number(k, v))?;
                            if !(out.speed.is_finite() && out.speed >= 0.0) {
                                return Err(err(format!("speed {v} must be finite and >= 0")));
                            }
                        }
                        "start_timestamp" => out.start_timestamp_us = v.parse().map_err(|_| number(k, v))?,
                        _ => {
                            return Err(err(format!(
                                "unknown file option `{k}` (mode, speed, start_timestamp)"
                            )));
                        }
                    }
                }
                Ok(Url::File(out))
            }
            "memq" => {
                if !network.is_empty() || !options.is_empty() {
                    return Err(err("memq:// takes no network and no options".to_owned()));
                }
                Ok(Url::Memq)
            }
            other => Err(err(format!("unknown provider `{other}` (udpm, file, memq)"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_as_liblcm_reads_them() {
        assert_eq!(UdpmUrl::parse("udpm://").unwrap(), UdpmUrl::DEFAULT);
        assert_eq!(Url::parse("").unwrap(), Url::Udpm(UdpmUrl::DEFAULT));
        let u = UdpmUrl::parse("udpm://239.255.1.2:7000?ttl=1&recv_buf_size=2097152").unwrap();
        assert_eq!(
            (u.group, u.port, u.ttl, u.recv_buf_size),
            (Ipv4Addr::new(239, 255, 1, 2), 7000, 1, Some(2_097_152))
        );
        assert_eq!(
            Url::parse("file:///tmp/x.lcm?mode=w").unwrap(),
            Url::File(FileUrl {
                path: "/tmp/x.lcm".into(),
                mode: FileMode::Write,
                speed: 1.0,
                start_timestamp_us: 0
            })
        );
        let Url::File(f) = Url::parse("file://rel.log?speed=0&start_timestamp=5").unwrap() else {
            panic!("not a file URL");
        };
        assert_eq!(
            (f.path, f.mode, f.speed, f.start_timestamp_us),
            ("rel.log".into(), FileMode::Read, 0.0, 5)
        );
        assert_eq!(Url::parse("memq://").unwrap(), Url::Memq);
    }

    #[test]
    fn errors_name_what_is_wrong() {
        for (bad, says) in [
            ("udp://x", "unknown provider `udp`"),
            ("udpm://10.0.0.1:7667", "not a multicast address"),
            ("udpm://239.255.76.67:x", "port `x`"),
            ("udpm://239.255.76.67:7667?tll=1", "unknown udpm option `tll`"),
            ("udpm://239.255.76.67:7667?ttl", "no `=value`"),
            ("file://", "needs a path"),
            ("file:///x?mode=rw", "mode `rw`"),
            ("file:///x?speed=-1", "speed -1"),
            ("memq://x", "memq://"),
            ("239.255.76.67", "provider://"),
        ] {
            let e = Url::parse(bad).unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }
}
