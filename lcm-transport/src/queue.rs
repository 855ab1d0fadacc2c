//! Bounded per-subscription queues. Each subscription holds at most `capacity` messages;
//! when a message arrives at a full queue the overflow policy decides which one is lost
//! (liblcm always drops the newest, lcm-proj/lcm#345; the default here drops the oldest so
//! a slow consumer always sees the latest data), and the loss is counted.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use lcm_types::{DecodeError, Message};

/// What a full queue gives up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Overflow {
    /// Drop the oldest queued message (the default: the consumer sees the latest).
    #[default]
    DropOldest,
    /// Drop the arriving message (liblcm's behaviour).
    DropNewest,
}

/// How a subscription queues.
#[derive(Debug, Clone)]
pub struct SubscribeOptions {
    /// Most messages held (>= 1).
    pub capacity: usize,
    /// Which message a full queue loses.
    pub overflow: Overflow,
    /// Rung whenever this subscription receives a message.
    pub doorbell: Option<Doorbell>,
}

impl Default for SubscribeOptions {
    fn default() -> Self {
        Self {
            capacity: 30,
            overflow: Overflow::DropOldest,
            doorbell: None,
        }
    }
}

impl SubscribeOptions {
    /// Only the latest message is kept: a newer one replaces it.
    pub fn latest() -> Self {
        Self {
            capacity: 1,
            ..Self::default()
        }
    }

    /// The same options, ringing `bell` on each message.
    pub fn with_doorbell(mut self, bell: &Doorbell) -> Self {
        self.doorbell = Some(bell.clone());
        self
    }
}

/// One received message.
#[derive(Debug, Clone)]
pub struct Received {
    /// The channel it came on (one name shared by all its messages).
    pub channel: Arc<str>,
    /// Its bytes (shared between the subscriptions that matched).
    pub data: Arc<Vec<u8>>,
    /// When it was received (µs since the epoch; the log's timestamp in file playback).
    pub recv_utime: i64,
}

impl Received {
    /// Decodes the message as `M`.
    pub fn decode<M: Message>(&self) -> Result<M, DecodeError> {
        M::decode(&self.data)
    }

    /// Decodes the message into `m`, keeping its buffers ([`Message::decode_into`]).
    pub fn decode_into<M: Message>(&self, m: &mut M) -> Result<(), DecodeError> {
        m.decode_into(&self.data)
    }
}

/// Wakes a waiter when any of the subscriptions it was given to receives a message, so
/// one thread can wait on several channels.
#[derive(Debug, Clone, Default)]
pub struct Doorbell(Arc<(Mutex<u64>, Condvar)>);

impl Doorbell {
    /// A new doorbell.
    pub fn new() -> Self {
        Self::default()
    }

    fn ring(&self) {
        let (m, c) = &*self.0;
        *lock(m) += 1;
        c.notify_all();
    }

    /// How many times it has rung.
    pub fn rings(&self) -> u64 {
        *lock(&self.0.0)
    }

    /// Waits until it rings more than `seen` times or `timeout` passes; returns the count.
    pub fn wait(&self, seen: u64, timeout: Duration) -> u64 {
        let (m, c) = &*self.0;
        let deadline = Instant::now() + timeout;
        let mut n = lock(m);
        while *n <= seen {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            n = c
                .wait_timeout(n, left)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
        *n
    }
}

/// A poisoned lock only means another thread panicked while holding it; the queue's
/// contents are still consistent (every critical section is a single push or pop).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

pub(crate) struct Queue {
    items: Mutex<(VecDeque<Received>, bool)>,
    ready: Condvar,
    capacity: usize,
    overflow: Overflow,
    doorbell: Option<Doorbell>,
    dropped: AtomicU64,
    received: AtomicU64,
}

impl Queue {
    pub(crate) fn new(opts: SubscribeOptions) -> Self {
        Self {
            items: Mutex::new((VecDeque::new(), false)),
            ready: Condvar::new(),
            capacity: opts.capacity.max(1),
            overflow: opts.overflow,
            doorbell: opts.doorbell,
            dropped: AtomicU64::new(0),
            received: AtomicU64::new(0),
        }
    }

    pub(crate) fn push(&self, m: Received) {
        {
            let mut g = lock(&self.items);
            self.received.fetch_add(1, Ordering::Relaxed);
            if g.0.len() >= self.capacity {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                match self.overflow {
                    Overflow::DropNewest => return,
                    Overflow::DropOldest => {
                        g.0.pop_front();
                    }
                }
            }
            g.0.push_back(m);
        }
        self.ready.notify_all();
        if let Some(b) = &self.doorbell {
            b.ring();
        }
    }

    pub(crate) fn close(&self) {
        lock(&self.items).1 = true;
        self.ready.notify_all();
        if let Some(b) = &self.doorbell {
            b.ring();
        }
    }
}

/// A subscription: a bounded queue filled by the transport. Dropping it unsubscribes.
pub struct Subscription {
    pub(crate) queue: Arc<Queue>,
    pub(crate) pattern: String,
}

impl Subscription {
    /// The channel pattern (a regular expression matched against the whole channel name).
    pub fn pattern(&self) -> &str {
        &self.pattern
    }

    /// The oldest queued message, without waiting.
    pub fn try_recv(&self) -> Option<Received> {
        lock(&self.queue.items).0.pop_front()
    }

    /// The oldest queued message, waiting up to `timeout`; `None` when the time runs out
    /// or the transport has shut down.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Received> {
        let deadline = Instant::now() + timeout;
        let mut g = lock(&self.queue.items);
        loop {
            if let Some(m) = g.0.pop_front() {
                return Some(m);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if g.1 || left.is_zero() {
                return None;
            }
            g = self
                .queue
                .ready
                .wait_timeout(g, left)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }

    /// The newest queued message, discarding (and counting as dropped) the older ones.
    pub fn latest(&self) -> Option<Received> {
        let mut g = lock(&self.queue.items);
        let n = g.0.len();
        if n > 1 {
            self.queue.dropped.fetch_add(n as u64 - 1, Ordering::Relaxed);
        }
        let last = g.0.pop_back();
        g.0.clear();
        last
    }

    /// Messages queued now.
    pub fn len(&self) -> usize {
        lock(&self.queue.items).0.len()
    }

    /// Whether nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Messages lost to the overflow policy (or discarded by [`Subscription::latest`]).
    pub fn dropped(&self) -> u64 {
        self.queue.dropped.load(Ordering::Relaxed)
    }

    /// Messages delivered to this subscription (queued or dropped).
    pub fn received(&self) -> u64 {
        self.queue.received.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(i: u8) -> Received {
        Received {
            channel: "C".into(),
            data: Arc::new(vec![i]),
            recv_utime: i64::from(i),
        }
    }

    fn sub(capacity: usize, overflow: Overflow) -> Subscription {
        Subscription {
            queue: Arc::new(Queue::new(SubscribeOptions {
                capacity,
                overflow,
                doorbell: None,
            })),
            pattern: "C".into(),
        }
    }

    #[test]
    fn full_queue_drops_by_policy_and_counts() {
        for (overflow, kept) in [(Overflow::DropOldest, [3u8, 4]), (Overflow::DropNewest, [0, 1])] {
            let s = sub(2, overflow);
            (0..5).for_each(|i| s.queue.push(msg(i)));
            assert_eq!((s.dropped(), s.received(), s.len()), (3, 5, 2));
            let got: Vec<u8> = std::iter::from_fn(|| s.try_recv()).map(|m| m.data[0]).collect();
            assert_eq!(got, kept, "{overflow:?}");
        }
    }

    #[test]
    fn latest_keeps_the_newest_and_counts_the_rest() {
        let s = sub(10, Overflow::DropOldest);
        (0..4).for_each(|i| s.queue.push(msg(i)));
        assert_eq!(s.latest().map(|m| m.data[0]), Some(3));
        assert!(s.is_empty());
        assert_eq!(s.dropped(), 3);
        assert!(s.latest().is_none());
    }

    #[test]
    fn doorbell_wakes_a_waiter_from_another_thread() {
        let bell = Doorbell::new();
        let q = Arc::new(Queue::new(SubscribeOptions::default().with_doorbell(&bell)));
        let q2 = Arc::clone(&q);
        let t = std::thread::spawn(move || q2.push(msg(7)));
        // Bounded wait: a lost wake-up shows as a count of 0 after 10 s, not a hang.
        let n = bell.wait(0, Duration::from_secs(10));
        t.join().unwrap();
        assert_eq!(n, 1);
        assert_eq!(bell.wait(1, Duration::ZERO), 1);
    }

    #[test]
    fn closed_queue_returns_none_at_once() {
        let s = sub(2, Overflow::DropOldest);
        s.queue.push(msg(1));
        s.queue.close();
        assert_eq!(
            s.recv_timeout(Duration::from_secs(60)).map(|m| m.data[0]),
            Some(1)
        );
        assert!(s.recv_timeout(Duration::from_secs(60)).is_none());
    }
}
