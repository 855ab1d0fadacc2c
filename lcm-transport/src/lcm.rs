//! [`Lcm`], the handle a process uses: open a URL, publish bytes or typed messages,
//! subscribe to channel patterns with bounded queues.
//!
//! Delivery runs on a background thread per handle (udpm: the socket reader; file: the
//! playback); subscribers take messages from their own queue, so a slow consumer never
//! blocks the network or other subscribers. As with liblcm, a udpm handle receives its own
//! publications (multicast loopback), and a channel pattern is a regular expression that
//! must match the whole channel name.

use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use lcm_types::{EncodeError, Message};
use regex::Regex;

use crate::eventlog::{self, Event, LogError};
use crate::queue::{Queue, Received, SubscribeOptions, Subscription, lock};
use crate::recycle::Recycler;
use crate::socket::{Publisher, Receiver, ReceiverCounters};
use crate::udpm::UdpmError;
use crate::url::{FileMode, FileUrl, Url, UrlError};

/// What went wrong opening, publishing or subscribing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// The URL.
    #[error(transparent)]
    Url(#[from] UrlError),
    /// A socket or file operation.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A channel pattern that is not a regular expression.
    #[error("channel pattern `{pattern}` is not a regular expression: {reason}")]
    Pattern {
        /// The pattern.
        pattern: String,
        /// Why.
        reason: String,
    },
    /// The message could not be encoded.
    #[error(transparent)]
    Encode(#[from] EncodeError),
    /// The message cannot be sent over udpm (channel or size).
    #[error(transparent)]
    Udpm(#[from] UdpmError),
    /// A log to play back is malformed.
    #[error("log {path}: {source}")]
    Log {
        /// The log.
        path: PathBuf,
        /// What is wrong.
        source: LogError,
    },
    /// Publishing on a handle that plays a log back.
    #[error("cannot publish on `{0}`: it is opened for playback (mode=r)")]
    ReadOnly(String),
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> TransportError {
    let what = what.into();
    move |source| TransportError::Io { what, source }
}

/// Microseconds since the Unix epoch, now.
pub fn now_utime() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_micros()).unwrap_or(i64::MAX))
}

/// Transport-level counts of a handle.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Stats {
    /// udpm reception (zero for other providers).
    pub udpm: ReceiverCounters,
    /// Messages handed to the subscriptions (each message once, however many matched).
    pub dispatched: u64,
    /// Socket errors the receive thread survived.
    pub io_errors: u64,
    /// The last of them.
    pub last_io_error: Option<String>,
}

struct Sub {
    regex: Regex,
    queue: Weak<Queue>,
}

#[derive(Default)]
struct Core {
    subs: Mutex<Vec<Sub>>,
    stop: AtomicBool,
    stats: Mutex<Stats>,
    dispatched: AtomicU64,
    playback_done: AtomicBool,
    /// Buffers the udpm receive thread is asked to keep ready: `(count, bytes)`.
    reserve: Mutex<Option<(usize, usize)>>,
}

impl Core {
    fn dispatch(&self, channel: &Arc<str>, data: &Arc<Vec<u8>>, recv_utime: i64) {
        self.dispatched.fetch_add(1, Ordering::Relaxed);
        let mut subs = lock(&self.subs);
        subs.retain(|s| s.queue.strong_count() > 0);
        for s in subs.iter() {
            if let Some(q) = s.queue.upgrade()
                && s.regex.is_match(channel)
            {
                q.push(Received {
                    channel: Arc::clone(channel),
                    data: Arc::clone(data),
                    recv_utime,
                });
            }
        }
    }

    /// Whether a live subscription matches `channel`.
    fn wanted(&self, channel: &str) -> bool {
        lock(&self.subs)
            .iter()
            .any(|s| s.queue.strong_count() > 0 && s.regex.is_match(channel))
    }

    fn close_all(&self) {
        for s in lock(&self.subs).iter() {
            if let Some(q) = s.queue.upgrade() {
                q.close();
            }
        }
    }
}

enum Provider {
    Udpm(Mutex<Publisher>),
    /// The buffers of the messages published.
    Memq(Mutex<Recycler>),
    Write(Mutex<(File, i64)>),
    Read(Mutex<Option<(FileUrl, Vec<Event>)>>),
}

/// An LCM handle on one URL.
pub struct Lcm {
    url: String,
    core: Arc<Core>,
    provider: Provider,
    threads: Mutex<Vec<JoinHandle<()>>>,
    recv_buffer: Option<(usize, usize)>,
    /// The encoding of the message being published.
    encoded: Mutex<Vec<u8>>,
}

impl Lcm {
    /// Opens the URL in `LCM_DEFAULT_URL`, or liblcm's default.
    pub fn from_env() -> Result<Self, TransportError> {
        let url = match std::env::var(crate::url::ENV_VAR) {
            Ok(s) if !s.trim().is_empty() => s,
            _ => crate::url::DEFAULT_URL.to_owned(),
        };
        Self::new(&url)
    }

    /// Opens `url` (see [`crate::url`]). A udpm handle starts receiving at once; a log
    /// opened for reading is checked whole now and played by [`Lcm::start`].
    pub fn new(url: &str) -> Result<Self, TransportError> {
        Self::with_recv_buffer(url, None)
    }

    /// Opens `url` as [`Lcm::new`] does; a udpm URL without `recv_buf_size` asks the kernel
    /// for `default_bytes` of receive buffer (when given) instead of leaving its default.
    /// [`Lcm::recv_buffer`] tells what was granted.
    pub fn with_recv_buffer(url: &str, default_bytes: Option<usize>) -> Result<Self, TransportError> {
        let core = Arc::new(Core::default());
        let mut threads = Vec::new();
        let mut recv_buffer = None;
        let provider = match Url::parse(url)? {
            Url::Udpm(mut u) => {
                if u.recv_buf_size.is_none() {
                    u.recv_buf_size = default_bytes;
                }
                let publisher = Publisher::new(&u).map_err(io(format!("opening a udpm sender for {url}")))?;
                let receiver =
                    Receiver::new(&u).map_err(io(format!("joining {}:{} for {url}", u.group, u.port)))?;
                if let (Some(asked), Ok(granted)) = (u.recv_buf_size, receiver.recv_buffer_size()) {
                    recv_buffer = Some((asked, granted));
                }
                let c = Arc::clone(&core);
                threads.push(
                    std::thread::Builder::new()
                        .name("lcm-udpm-recv".into())
                        .spawn(move || udpm_loop(receiver, &c))
                        .map_err(io("starting the udpm receive thread"))?,
                );
                Provider::Udpm(Mutex::new(publisher))
            }
            Url::Memq => Provider::Memq(Mutex::default()),
            Url::File(f) => match f.mode {
                FileMode::Write | FileMode::Append => {
                    let file = std::fs::OpenOptions::new()
                        .create(true)
                        .write(true)
                        .append(f.mode == FileMode::Append)
                        .truncate(f.mode == FileMode::Write)
                        .open(&f.path)
                        .map_err(io(format!("opening log {} for writing", f.path.display())))?;
                    let next = if f.mode == FileMode::Append {
                        next_event_number(&f.path)?
                    } else {
                        0
                    };
                    Provider::Write(Mutex::new((file, next)))
                }
                FileMode::Read => {
                    let bytes =
                        std::fs::read(&f.path).map_err(io(format!("reading log {}", f.path.display())))?;
                    let events = eventlog::parse(&bytes).map_err(|source| TransportError::Log {
                        path: f.path.clone(),
                        source,
                    })?;
                    Provider::Read(Mutex::new(Some((f, events))))
                }
            },
        };
        Ok(Self {
            url: url.to_owned(),
            core,
            provider,
            threads: Mutex::new(threads),
            recv_buffer,
            encoded: Mutex::default(),
        })
    }

    /// The udpm receive buffer asked for and the one the kernel granted (bytes; Linux
    /// reports twice what it books for data), when one was asked for. Granted below asked
    /// means the kernel's `net.core.rmem_max` capped it.
    pub fn recv_buffer(&self) -> Option<(usize, usize)> {
        self.recv_buffer
    }

    /// The URL this handle was opened with.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Starts delivery where it waits for subscribers: plays a log opened with `mode=r`
    /// (once; its subscriptions are closed at the end of the log). A no-op otherwise.
    pub fn start(&self) -> Result<(), TransportError> {
        let Provider::Read(pending) = &self.provider else {
            return Ok(());
        };
        let Some((f, events)) = lock(pending).take() else {
            return Ok(());
        };
        let c = Arc::clone(&self.core);
        let t = std::thread::Builder::new()
            .name("lcm-file-play".into())
            .spawn(move || play(&f, events, &c))
            .map_err(io("starting log playback"))?;
        lock(&self.threads).push(t);
        Ok(())
    }

    /// Whether a log played by [`Lcm::start`] has been delivered to its end.
    pub fn playback_done(&self) -> bool {
        self.core.playback_done.load(Ordering::Acquire)
    }

    /// Subscribes to every channel matching `pattern` (a whole-name regular expression).
    pub fn subscribe(&self, pattern: &str, opts: SubscribeOptions) -> Result<Subscription, TransportError> {
        let regex = Regex::new(&format!("^(?:{pattern})$")).map_err(|e| TransportError::Pattern {
            pattern: pattern.to_owned(),
            reason: e.to_string(),
        })?;
        let queue = Arc::new(Queue::new(opts));
        lock(&self.core.subs).push(Sub {
            regex,
            queue: Arc::downgrade(&queue),
        });
        Ok(Subscription {
            queue,
            pattern: pattern.to_owned(),
        })
    }

    /// Publishes `data` on `channel`.
    pub fn publish(&self, channel: &str, data: &[u8]) -> Result<(), TransportError> {
        if channel.is_empty() || channel.len() > crate::udpm::MAX_CHANNEL_LEN || channel.contains('\0') {
            return Err(UdpmError::BadChannel.into());
        }
        match &self.provider {
            Provider::Udpm(p) => lock(p)
                .publish(channel, data)
                .map_err(|e| io(format!("publishing on {channel}"))(e)),
            Provider::Memq(recycler) => {
                let mut r = lock(recycler);
                let (name, bytes) = (r.channel(channel), r.filled(data));
                self.core.dispatch(&name, &bytes, now_utime());
                r.give(bytes);
                Ok(())
            }
            Provider::Write(w) => {
                let mut g = lock(w);
                let event = Event {
                    event_number: g.1,
                    timestamp_us: now_utime(),
                    channel: channel.to_owned(),
                    data: data.to_vec(),
                };
                let mut bytes = Vec::with_capacity(eventlog::HEADER_LEN + channel.len() + data.len());
                eventlog::write(&event, &mut bytes).map_err(|source| TransportError::Log {
                    path: PathBuf::from(&self.url),
                    source,
                })?;
                g.0.write_all(&bytes)
                    .map_err(|e| io(format!("writing {}", self.url))(e))?;
                g.0.flush().map_err(|e| io(format!("flushing {}", self.url))(e))?;
                g.1 += 1;
                Ok(())
            }
            Provider::Read(_) => Err(TransportError::ReadOnly(self.url.clone())),
        }
    }

    /// Encodes `msg` and publishes it on `channel` (into a buffer the handle keeps: a
    /// steady stream of messages allocates nothing).
    pub fn publish_message<M: Message>(&self, channel: &str, msg: &M) -> Result<(), TransportError> {
        let mut encoded = lock(&self.encoded);
        msg.encode_into(&mut encoded)?;
        self.publish(channel, &encoded)
    }

    /// Transport counts so far.
    pub fn stats(&self) -> Stats {
        let mut s = lock(&self.core.stats).clone();
        s.dispatched = self.core.dispatched.load(Ordering::Relaxed);
        s
    }

    /// How many message buffers a `memq://` handle keeps for the messages published on it
    /// (none for other providers). The pool grows to the most messages held at once (by
    /// subscriptions not yet read, or being published) and then stays: a stream in its
    /// steady state publishes without allocating once it has stopped growing.
    pub fn kept_buffers(&self) -> Option<usize> {
        match &self.provider {
            Provider::Memq(r) => Some(lock(r).kept()),
            _ => None,
        }
    }

    /// Keeps `count` message buffers of room for `bytes` each ready for the messages this
    /// handle receives (udpm) or publishes (memq), their memory taken now: a consumer that
    /// knows how many of its largest messages are held at once (one being reassembled, one
    /// waiting in a `latest()` subscription, one being decoded) takes their memory at the
    /// start of a stream, not at whatever moment that first happens. Bounded as the pool
    /// is ([`crate::recycle::KEPT_BUFFERS`], [`crate::recycle::KEPT_BYTES`]). A udpm
    /// handle's receive thread makes them between two messages (once the one it is reading
    /// completes, or at its 50 ms tick); a no-op for a log.
    pub fn reserve_buffers(&self, count: usize, bytes: usize) {
        match &self.provider {
            Provider::Udpm(_) => *lock(&self.core.reserve) = Some((count, bytes)),
            Provider::Memq(r) => {
                lock(r).reserve(count, bytes);
            }
            Provider::Write(_) | Provider::Read(_) => {}
        }
    }

    /// The udpm reception counts of [`Lcm::stats`], without copying the rest (no
    /// allocation: for a heartbeat).
    pub fn udpm_counters(&self) -> ReceiverCounters {
        lock(&self.core.stats).udpm
    }
}

impl Drop for Lcm {
    fn drop(&mut self) {
        self.core.stop.store(true, Ordering::Release);
        for t in lock(&self.threads).drain(..) {
            let _ = t.join();
        }
        self.core.close_all();
    }
}

fn udpm_loop(mut receiver: Receiver, core: &Core) {
    // The read timeout bounds how long a dropped handle waits for this thread.
    let tick = Duration::from_millis(50);
    while !core.stop.load(Ordering::Acquire) {
        if let Some((count, bytes)) = lock(&core.reserve).take() {
            receiver.reserve(count, bytes);
        }
        let got = receiver.recv_wanted(tick, &|channel| core.wanted(channel));
        let mut stats = lock(&core.stats);
        stats.udpm = receiver.counters();
        match got {
            Ok(Some((channel, data))) => {
                drop(stats);
                core.dispatch(&channel, &data, now_utime());
                receiver.recycle(data);
            }
            Ok(None) => {}
            Err(e) => {
                // Never let a socket error end reception; count it, say what it was, and
                // back off so a persistent error does not spin.
                stats.io_errors += 1;
                stats.last_io_error = Some(e.to_string());
                drop(stats);
                std::thread::sleep(tick);
            }
        }
    }
}

fn play(f: &FileUrl, events: Vec<Event>, core: &Core) {
    let start = Instant::now();
    let mut first: Option<i64> = None;
    for e in events {
        if e.timestamp_us < f.start_timestamp_us {
            continue;
        }
        let t0 = *first.get_or_insert(e.timestamp_us);
        if f.speed > 0.0 {
            let due = Duration::from_secs_f64((e.timestamp_us - t0).max(0) as f64 * 1e-6 / f.speed);
            while let Some(left) = due.checked_sub(start.elapsed()) {
                if core.stop.load(Ordering::Acquire) || left.is_zero() {
                    break;
                }
                std::thread::sleep(left.min(Duration::from_millis(50)));
            }
        }
        if core.stop.load(Ordering::Acquire) {
            return;
        }
        core.dispatch(&Arc::from(e.channel), &Arc::new(e.data), e.timestamp_us);
    }
    core.playback_done.store(true, Ordering::Release);
    core.close_all();
}

/// The event number after the last one in an existing log (0 for a missing or empty one).
fn next_event_number(path: &std::path::Path) -> Result<i64, TransportError> {
    match std::fs::read(path) {
        Ok(bytes) => eventlog::parse(&bytes)
            .map(|ev| ev.last().map_or(0, |e| e.event_number + 1))
            .map_err(|source| TransportError::Log {
                path: path.to_owned(),
                source,
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(0),
        Err(e) => Err(io(format!("reading log {}", path.display()))(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::queue::Overflow;
    use lcm_types::exo::GaitStateT;

    const WAIT: Duration = Duration::from_secs(10);

    #[test]
    fn memq_delivers_by_whole_name_pattern_and_typed() {
        let lcm = Lcm::new("memq://").unwrap();
        let all = lcm.subscribe("EXO_.*", SubscribeOptions::default()).unwrap();
        let gait = lcm.subscribe("EXO_GAIT", SubscribeOptions::default()).unwrap();
        let msg = GaitStateT {
            utime: 5,
            swing_side: GaitStateT::RIGHT,
            support_heel_y_m: 0.235,
            ..Default::default()
        };
        lcm.publish_message("EXO_GAIT", &msg).unwrap();
        lcm.publish("EXO_GAIT_STATE", b"x").unwrap();
        lcm.publish("OTHER", b"y").unwrap();
        assert_eq!(all.len(), 2);
        assert_eq!(gait.len(), 1, "the pattern must match the whole name");
        assert_eq!(
            gait.recv_timeout(WAIT).unwrap().decode::<GaitStateT>().unwrap(),
            msg
        );
        assert!(matches!(
            lcm.subscribe("EXO_(", SubscribeOptions::default()),
            Err(TransportError::Pattern { .. })
        ));
        assert!(matches!(lcm.publish("", b""), Err(TransportError::Udpm(_))));
    }

    #[test]
    fn memq_keeps_as_many_buffers_as_messages_are_held_at_once() {
        let lcm = Lcm::new("memq://").unwrap();
        assert_eq!(lcm.kept_buffers(), Some(0));
        let held = lcm.subscribe("HELD", SubscribeOptions::latest()).unwrap();
        let read = lcm.subscribe("READ", SubscribeOptions::latest()).unwrap();
        lcm.publish("HELD", b"1").unwrap();
        for k in 0..5u8 {
            lcm.publish("READ", &[k]).unwrap();
            assert_eq!(read.recv_timeout(WAIT).unwrap().data.as_slice(), &[k]);
        }
        assert_eq!(lcm.kept_buffers(), Some(2), "one held, one going round");
        // With a message read and kept, a newer held one needs a third buffer (the one it
        // replaces is let go only once the newer is made).
        lcm.publish("READ", b"r").unwrap();
        let kept = read.recv_timeout(WAIT).unwrap();
        lcm.publish("HELD", b"2").unwrap();
        assert_eq!(lcm.kept_buffers(), Some(3));
        drop((held, kept));
        for _ in 0..5 {
            lcm.publish("READ", b"x").unwrap();
            read.recv_timeout(WAIT).unwrap();
        }
        assert_eq!(lcm.kept_buffers(), Some(3), "the pool never shrinks");
        let path = std::env::temp_dir().join(format!("kept-{}.lcm", std::process::id()));
        let file = Lcm::new(&format!("file://{}?mode=w", path.display())).unwrap();
        assert_eq!(file.kept_buffers(), None);
        drop(file);
        let _ = std::fs::remove_file(path);
    }

    #[test]
    fn memq_reserved_buffers_take_the_messages_held_at_once() {
        let lcm = Lcm::new("memq://").unwrap();
        lcm.reserve_buffers(3, 1000);
        assert_eq!(lcm.kept_buffers(), Some(3));
        let frames = lcm.subscribe("F", SubscribeOptions::default()).unwrap();
        for k in 0..3u8 {
            lcm.publish("F", &[k; 1000]).unwrap();
        }
        assert_eq!(frames.len(), 3);
        assert_eq!(lcm.kept_buffers(), Some(3), "three held, in the three reserved");
        lcm.publish("F", &[9; 1000]).unwrap();
        assert_eq!(lcm.kept_buffers(), Some(4), "a fourth held: one more");
        // A log has no pool: nothing to reserve.
        let path = std::env::temp_dir().join(format!("reserve-{}.lcm", std::process::id()));
        let file = Lcm::new(&format!("file://{}?mode=w", path.display())).unwrap();
        file.reserve_buffers(3, 1000);
        assert_eq!(file.kept_buffers(), None);
        drop(file);
        let _ = std::fs::remove_file(path);
    }

    #[test]
    fn dropping_a_subscription_unsubscribes() {
        let lcm = Lcm::new("memq://").unwrap();
        let a = lcm.subscribe("A", SubscribeOptions::default()).unwrap();
        drop(lcm.subscribe("A", SubscribeOptions::default()).unwrap());
        lcm.publish("A", b"1").unwrap();
        assert_eq!(lock(&lcm.core.subs).len(), 1);
        assert_eq!(a.len(), 1);
    }

    #[test]
    fn bounded_queue_policies_on_a_live_handle() {
        let lcm = Lcm::new("memq://").unwrap();
        let oldest = lcm.subscribe("C", SubscribeOptions::latest()).unwrap();
        let newest = lcm
            .subscribe(
                "C",
                SubscribeOptions {
                    capacity: 1,
                    overflow: Overflow::DropNewest,
                    doorbell: None,
                },
            )
            .unwrap();
        for i in 0..100u8 {
            lcm.publish("C", &[i]).unwrap();
        }
        assert_eq!(oldest.try_recv().unwrap().data[0], 99);
        assert_eq!(newest.try_recv().unwrap().data[0], 0);
        assert_eq!((oldest.dropped(), newest.dropped()), (99, 99));
    }

    #[test]
    fn a_written_log_plays_back_in_order_and_then_closes() {
        let dir = std::env::temp_dir().join(format!("lcm-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("w.lcm");
        {
            let w = Lcm::new(&format!("file://{}?mode=w", path.display())).unwrap();
            for i in 0..3u8 {
                w.publish(&format!("CH{i}"), &[i; 5]).unwrap();
            }
        }
        {
            let a = Lcm::new(&format!("file://{}?mode=a", path.display())).unwrap();
            a.publish("CH3", &[3; 5]).unwrap();
        }
        let events = eventlog::parse(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(
            events.iter().map(|e| e.event_number).collect::<Vec<_>>(),
            [0, 1, 2, 3]
        );
        let r = Lcm::new(&format!("file://{}?speed=0", path.display())).unwrap();
        assert!(matches!(r.publish("X", b""), Err(TransportError::ReadOnly(_))));
        let sub = r.subscribe("CH[0-9]", SubscribeOptions::default()).unwrap();
        r.start().unwrap();
        let got: Vec<(String, Vec<u8>)> = std::iter::from_fn(|| sub.recv_timeout(WAIT))
            .map(|m| (m.channel.to_string(), m.data.to_vec()))
            .collect();
        assert!(r.playback_done());
        assert_eq!(got.len(), 4);
        for (i, (ch, data)) in got.iter().enumerate() {
            assert_eq!(
                (ch.as_str(), data.as_slice()),
                (format!("CH{i}").as_str(), &[i as u8; 5][..])
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_lcm_logger_reference_log_plays_through_a_file_url() {
        let log = format!(
            "{}/../../shared/reference/lcm/lcm-logger-written.lcmlog",
            env!("CARGO_MANIFEST_DIR")
        );
        let events = eventlog::parse(&std::fs::read(&log).unwrap()).unwrap();
        let r = Lcm::new(&format!("file://{log}?speed=0")).unwrap();
        let sub = r
            .subscribe(
                ".*",
                SubscribeOptions {
                    capacity: events.len(),
                    ..Default::default()
                },
            )
            .unwrap();
        r.start().unwrap();
        let got: Vec<Received> = std::iter::from_fn(|| sub.recv_timeout(WAIT)).collect();
        assert_eq!(got.len(), events.len());
        for (g, e) in got.iter().zip(&events) {
            assert_eq!(
                (&*g.channel, &*g.data, g.recv_utime),
                (e.channel.as_str(), &e.data, e.timestamp_us)
            );
        }
    }

    /// A log of events 0.4 s apart in log time, the first at 1 s.
    fn paced_log(name: &str) -> std::path::PathBuf {
        let mut bytes = Vec::new();
        for i in 0..4 {
            let e = eventlog::Event {
                event_number: i,
                timestamp_us: 1_000_000 + i * 400_000,
                channel: format!("P{i}"),
                data: vec![i as u8],
            };
            eventlog::write(&e, &mut bytes).unwrap();
        }
        let p = std::env::temp_dir().join(format!("lcm-paced-{name}-{}.lcm", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    /// Plays `url` and returns each event's channel and its arrival after the instant
    /// before playback started (so a slow first delivery cannot shorten the gaps).
    fn arrivals(url: &str) -> Vec<(String, Duration)> {
        let r = Lcm::new(url).unwrap();
        let sub = r.subscribe(".*", SubscribeOptions::default()).unwrap();
        let t0 = Instant::now();
        r.start().unwrap();
        let mut out = Vec::new();
        while let Some(m) = sub.recv_timeout(WAIT) {
            out.push((m.channel.to_string(), t0.elapsed()));
        }
        out
    }

    #[test]
    fn a_log_plays_at_its_speed_from_its_start_timestamp() {
        let p = paced_log("speed");
        // Half speed: 0.8 s apart at the least (a player never sends early; at speed 1 or
        // with the factor inverted they would come 0.4 or 0.2 s apart). Log times from
        // 1.4 s on: the first event is skipped.
        let got = arrivals(&format!(
            "file://{}?speed=0.5&start_timestamp=1400000",
            p.display()
        ));
        let channels: Vec<&str> = got.iter().map(|(c, _)| c.as_str()).collect();
        assert_eq!(channels, ["P1", "P2", "P3"]);
        for (k, (_, at)) in got.iter().enumerate() {
            assert!(
                *at >= Duration::from_millis(800 * k as u64),
                "{channels:?} arrived at {got:?}"
            );
        }
        // As fast as possible: all four.
        let fast = arrivals(&format!("file://{}?speed=0", p.display()));
        assert_eq!(fast.len(), 4);
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn missing_and_malformed_logs_are_named() {
        let e = Lcm::new("file:///nonexistent/x.lcm").err().unwrap().to_string();
        assert!(e.contains("/nonexistent/x.lcm"), "{e}");
        let p = std::env::temp_dir().join(format!("lcm-bad-{}.lcm", std::process::id()));
        std::fs::write(&p, b"not a log at all, 28 bytes and more").unwrap();
        let e = Lcm::new(&format!("file://{}", p.display())).err().unwrap();
        assert!(matches!(e, TransportError::Log { .. }), "{e}");
        std::fs::remove_file(&p).unwrap();
    }
}
