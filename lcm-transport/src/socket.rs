//! The udpm provider over real sockets: multicast publish, and a receive loop that
//! parses, reassembles and hands complete messages to the caller.

use std::collections::HashMap;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::sync::Arc;
use std::time::Duration;

use socket2::{Domain, Protocol, Socket, Type};

use crate::recycle::{Delivery, Recycler};
use crate::udpm::{self, Limits, Reassembler};
use crate::url::UdpmUrl;

/// A publisher to a udpm group.
pub struct Publisher {
    socket: UdpSocket,
    dest: SocketAddr,
    seq: u32,
    /// The datagram being sent.
    datagram: Vec<u8>,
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
            datagram: Vec::new(),
        })
    }

    /// Sends one message (fragmented as liblcm does when it is large).
    pub fn publish(&mut self, channel: &str, payload: &[u8]) -> std::io::Result<()> {
        let count = udpm::datagram_count(channel, payload)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        for index in 0..count {
            udpm::datagram_into(channel, payload, seq, index, count, &mut self.datagram);
            self.socket.send_to(&self.datagram, self.dest)?;
        }
        Ok(())
    }
}

/// Senders whose partial messages are tracked at once; the least recently heard is
/// forgotten beyond it.
const MAX_SENDERS: usize = 64;

/// What a [`Receiver`] has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReceiverCounters {
    /// Datagrams read from the socket.
    pub datagrams: u64,
    /// Datagrams that were not LCM's (bad magic, header, channel).
    pub malformed: u64,
    /// Fragments that contradicted their message.
    pub bad_fragments: u64,
    /// Partial messages dropped (over a limit, superseded, or their sender forgotten).
    pub dropped: u64,
    /// Whole messages delivered.
    pub messages: u64,
    /// Messages skipped because nobody listens on their channel.
    pub unwanted: u64,
}

/// Fragmented messages of unwanted channels remembered at once, so their later fragments
/// are skipped without being buffered.
const MAX_IGNORED: usize = 64;

/// A receiver on a udpm group: one [`Reassembler`] per sender, as fragments of two
/// senders may share a sequence number.
pub struct Receiver {
    socket: UdpSocket,
    limits: Limits,
    senders: HashMap<SocketAddr, (Reassembler, u64)>,
    clock: u64,
    retired: ReceiverCounters,
    buf: Vec<u8>,
    datagrams: u64,
    malformed: u64,
    messages: u64,
    unwanted: u64,
    ignored: std::collections::VecDeque<(SocketAddr, u32)>,
    recycler: Recycler,
}

impl Receiver {
    /// Joins the group (shared port, as liblcm binds it).
    pub fn new(url: &UdpmUrl) -> std::io::Result<Self> {
        Self::with_limits(url, Limits::default())
    }

    /// Joins the group with reassembly `limits` per sender.
    pub fn with_limits(url: &UdpmUrl, limits: Limits) -> std::io::Result<Self> {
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
            limits,
            senders: HashMap::new(),
            clock: 0,
            retired: ReceiverCounters::default(),
            buf: vec![0; 65_536],
            datagrams: 0,
            malformed: 0,
            messages: 0,
            unwanted: 0,
            ignored: std::collections::VecDeque::with_capacity(MAX_IGNORED),
            recycler: Recycler::default(),
        })
    }

    /// The receive buffer the kernel granted (bytes).
    pub fn recv_buffer_size(&self) -> std::io::Result<usize> {
        socket2::SockRef::from(&self.socket).recv_buffer_size()
    }

    /// Counts so far.
    pub fn counters(&self) -> ReceiverCounters {
        let mut c = self.retired;
        for (r, _) in self.senders.values() {
            c.bad_fragments += r.counters.malformed;
            c.dropped += r.counters.dropped;
        }
        c.datagrams = self.datagrams;
        c.malformed = self.malformed;
        c.messages = self.messages;
        c.unwanted = self.unwanted;
        c
    }

    fn reassembler(&mut self, from: SocketAddr) -> &mut Reassembler {
        self.clock += 1;
        if !self.senders.contains_key(&from) && self.senders.len() >= MAX_SENDERS {
            let oldest = self.senders.iter().min_by_key(|(_, (_, t))| *t).map(|(a, _)| *a);
            if let Some((r, _)) = oldest.and_then(|a| self.senders.remove(&a)) {
                self.retired.bad_fragments += r.counters.malformed;
                self.retired.dropped += r.counters.dropped + r.pending() as u64;
            }
        }
        let clock = self.clock;
        let limits = self.limits;
        let entry = self
            .senders
            .entry(from)
            .or_insert_with(|| (Reassembler::new(limits), clock));
        entry.1 = clock;
        &mut entry.0
    }

    /// A datagram of message `seq` came from `from`, wanted or not: its partial messages
    /// older than it have lost a fragment ([`Reassembler::supersede`]).
    fn supersede(&mut self, from: SocketAddr, seq: u32) {
        if let Some((r, _)) = self.senders.get_mut(&from) {
            r.supersede(seq);
        }
    }

    /// The next complete message within `timeout`, `None` when the time runs out.
    pub fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<(String, Vec<u8>)>> {
        let got = self.recv_wanted(timeout, &|_| true)?;
        Ok(got.map(|(c, data)| (c.to_string(), Arc::unwrap_or_clone(data))))
    }

    /// Takes back the buffer of a message [`Receiver::recv_wanted`] delivered, to be
    /// reused once nobody holds it.
    pub fn recycle(&mut self, data: Arc<Vec<u8>>) {
        self.recycler.give(data);
    }

    /// Keeps `count` buffers of room for `bytes` ready for the messages received
    /// ([`Recycler::reserve`]); how many there are.
    pub fn reserve(&mut self, count: usize, bytes: usize) -> usize {
        self.recycler.reserve(count, bytes)
    }

    /// As [`Receiver::recv`], skipping messages whose channel `wanted` refuses: a short
    /// one is dropped unread, a fragmented one is not buffered once its first fragment (the
    /// one naming the channel) has been seen. The message comes in a buffer of the
    /// receiver's own, and its channel name is shared: hand the buffer back with
    /// [`Receiver::recycle`] and a steady stream allocates nothing.
    pub fn recv_wanted(
        &mut self,
        timeout: Duration,
        wanted: &dyn Fn(&str) -> bool,
    ) -> std::io::Result<Option<Delivery>> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.socket.set_read_timeout(Some(left))?;
            let (n, from) = match self.socket.recv_from(&mut self.buf) {
                Ok(r) => r,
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
            self.datagrams += 1;
            // The buffer is taken out so a parsed datagram can borrow it while the
            // reassembler (also in self) is borrowed mutably.
            let buf = std::mem::take(&mut self.buf);
            let done = match udpm::parse(&buf[..n]) {
                Ok(udpm::Datagram::Short { seq, channel, .. }) if !wanted(channel) => {
                    self.unwanted += 1;
                    self.supersede(from, seq);
                    None
                }
                Ok(udpm::Datagram::Fragment { seq, channel, .. })
                    if self.ignored.contains(&(from, seq)) || channel.is_some_and(|c| !wanted(c)) =>
                {
                    self.supersede(from, seq);
                    if !self.ignored.contains(&(from, seq)) {
                        self.unwanted += 1;
                        if self.ignored.len() >= MAX_IGNORED {
                            self.ignored.pop_front();
                        }
                        self.ignored.push_back((from, seq));
                        // Fragments that came before the first one are let go too.
                        self.reassembler(from).forget(seq);
                    }
                    None
                }
                Ok(d) => {
                    let mut recycler = std::mem::take(&mut self.recycler);
                    let done = self.reassembler(from).push_into(d, &mut recycler);
                    self.recycler = recycler;
                    done
                }
                Err(_) => {
                    self.malformed += 1;
                    None
                }
            };
            self.buf = buf;
            if let Some(m) = done {
                self.messages += 1;
                return Ok(Some(m));
            }
        }
    }
}
