//! The udpm provider over real sockets: multicast publish, and a receive loop that
//! parses, reassembles and hands complete messages to the caller.

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::time::Duration;

use socket2::{Domain, Protocol, Socket, Type};

use crate::udpm::{self, Reassembler};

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

/// A URL liblcm would not accept.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad LCM URL `{url}`: {reason}")]
pub struct UrlError {
    /// The URL.
    pub url: String,
    /// What is wrong.
    pub reason: String,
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
        let err = |reason: &str| UrlError {
            url: url.to_owned(),
            reason: reason.to_owned(),
        };
        let rest = url
            .strip_prefix("udpm://")
            .ok_or_else(|| err("not a udpm:// URL"))?;
        let (addr, query) = rest.split_once('?').unwrap_or((rest, ""));
        let mut out = Self::DEFAULT;
        if !addr.is_empty() {
            let (g, p) = addr.split_once(':').unwrap_or((addr, "7667"));
            out.group = g.parse().map_err(|_| err("the group is not an IPv4 address"))?;
            out.port = p.parse().map_err(|_| err("the port is not a number"))?;
            if !out.group.is_multicast() {
                return Err(err("the group is not a multicast address"));
            }
        }
        for kv in query.split('&').filter(|s| !s.is_empty()) {
            match kv.split_once('=') {
                Some(("ttl", v)) => out.ttl = v.parse().map_err(|_| err("ttl is not a number"))?,
                Some(("recv_buf_size", v)) => {
                    out.recv_buf_size = Some(v.parse().map_err(|_| err("recv_buf_size is not a number"))?)
                }
                _ => return Err(err(&format!("unknown option `{kv}`"))),
            }
        }
        Ok(out)
    }
}

/// A publisher to a udpm group.
pub struct Publisher {
    socket: UdpSocket,
    dest: SocketAddr,
    seq: u32,
}

impl Publisher {
    /// Opens the sending socket.
    pub fn new(url: &UdpmUrl) -> std::io::Result<Self> {
        let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
        s.set_multicast_ttl_v4(url.ttl)?;
        s.set_multicast_loop_v4(true)?;
        s.bind(&SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)).into())?;
        Ok(Self {
            socket: s.into(),
            dest: SocketAddrV4::new(url.group, url.port).into(),
            seq: 0,
        })
    }

    /// Sends one message (fragmented as liblcm does when it is large).
    pub fn publish(&mut self, channel: &str, payload: &[u8]) -> std::io::Result<()> {
        let datagrams = udpm::encode(channel, payload, self.seq)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        self.seq = self.seq.wrapping_add(1);
        for d in datagrams {
            self.socket.send_to(&d, self.dest)?;
        }
        Ok(())
    }
}

/// A receiver on a udpm group.
pub struct Receiver {
    socket: UdpSocket,
    reassembler: Reassembler,
    buf: Vec<u8>,
    /// Datagrams that were not LCM's.
    pub malformed: u64,
}

impl Receiver {
    /// Joins the group (shared port, as liblcm binds it).
    pub fn new(url: &UdpmUrl) -> std::io::Result<Self> {
        let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
        s.set_reuse_address(true)?;
        s.set_reuse_port(true)?;
        if let Some(n) = url.recv_buf_size {
            s.set_recv_buffer_size(n)?;
        }
        s.bind(&SocketAddr::from((Ipv4Addr::UNSPECIFIED, url.port)).into())?;
        s.join_multicast_v4(&url.group, &Ipv4Addr::UNSPECIFIED)?;
        Ok(Self {
            socket: s.into(),
            reassembler: Reassembler::default(),
            buf: vec![0; 65_536],
            malformed: 0,
        })
    }

    /// The next complete message within `timeout`, `None` when the time runs out.
    pub fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<(String, Vec<u8>)>> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.socket.set_read_timeout(Some(left))?;
            let n = match self.socket.recv(&mut self.buf) {
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) => return Err(e),
            };
            match udpm::parse(&self.buf[..n]) {
                Ok(d) => {
                    if let Some(m) = self.reassembler.push(d) {
                        return Ok(Some(m));
                    }
                }
                Err(_) => self.malformed += 1,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_as_liblcm_reads_them() {
        assert_eq!(UdpmUrl::parse("udpm://").unwrap(), UdpmUrl::DEFAULT);
        let u = UdpmUrl::parse("udpm://239.255.1.2:7000?ttl=1&recv_buf_size=2097152").unwrap();
        assert_eq!(
            (u.group, u.port, u.ttl, u.recv_buf_size),
            (Ipv4Addr::new(239, 255, 1, 2), 7000, 1, Some(2_097_152))
        );
        for bad in [
            "udp://x",
            "udpm://10.0.0.1:7667",
            "udpm://239.255.76.67:x",
            "udpm://239.255.76.67:7667?tll=1",
        ] {
            assert!(UdpmUrl::parse(bad).is_err(), "{bad}");
        }
    }
}
