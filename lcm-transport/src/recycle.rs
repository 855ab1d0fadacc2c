//! Message buffers and channel names kept from message to message, so that a steady
//! stream of messages is received and delivered without allocating.
//!
//! A buffer handed to the subscriptions (an `Arc` shared by their queues) comes back to its
//! [`Recycler`] at once and is taken again once every subscription has let go of it (the
//! recycler holds the only reference). Channel names are kept once each and shared.

use std::sync::Arc;

/// A message to deliver: its channel's shared name and its bytes in a recycled buffer.
pub type Delivery = (Arc<str>, Arc<Vec<u8>>);

/// Buffers kept for reuse; one beyond them is freed when it comes back.
pub const KEPT_BUFFERS: usize = 8;

/// Channel names kept; a name beyond them is allocated for each message.
pub const KEPT_CHANNELS: usize = 64;

/// The buffers and channel names of one receiving thread (or one memq handle). A new one
/// (the default) holds nothing and has allocated nothing.
#[derive(Debug, Default)]
pub struct Recycler {
    buffers: Vec<Arc<Vec<u8>>>,
    channels: Vec<Arc<str>>,
}

impl Recycler {
    /// An empty buffer nobody else holds, with room for `len` bytes: the kept one that
    /// fits most tightly, else the largest kept one (to be grown), else a new one. Small
    /// messages so take small buffers and large ones large, and no more buffers grow
    /// large than large messages are held at once.
    pub fn buffer(&mut self, len: usize) -> Arc<Vec<u8>> {
        let free = |b: &&Arc<Vec<u8>>| Arc::strong_count(b) == 1 && Arc::weak_count(b) == 0;
        let fits = self
            .buffers
            .iter()
            .enumerate()
            .filter(|(_, b)| free(b) && b.capacity() >= len)
            .min_by_key(|(_, b)| b.capacity());
        let pick = fits.or_else(|| {
            self.buffers
                .iter()
                .enumerate()
                .filter(|(_, b)| free(b))
                .max_by_key(|(_, b)| b.capacity())
        });
        let mut b = match pick.map(|(i, _)| i) {
            Some(i) => self.buffers.swap_remove(i),
            None => Arc::new(Vec::new()),
        };
        let v = Arc::make_mut(&mut b);
        v.clear();
        v.reserve(len);
        b
    }

    /// A buffer holding `bytes`.
    pub fn filled(&mut self, bytes: &[u8]) -> Arc<Vec<u8>> {
        let mut b = self.buffer(bytes.len());
        Arc::make_mut(&mut b).extend_from_slice(bytes);
        b
    }

    /// A buffer of `len` zero bytes.
    pub fn zeroed(&mut self, len: usize) -> Arc<Vec<u8>> {
        let mut b = self.buffer(len);
        Arc::make_mut(&mut b).resize(len, 0);
        b
    }

    /// Takes `b` back (it may still be held elsewhere: it is reused once it is not).
    pub fn give(&mut self, b: Arc<Vec<u8>>) {
        if self.buffers.len() < KEPT_BUFFERS {
            self.buffers.push(b);
        }
    }

    /// The shared name `name`.
    pub fn channel(&mut self, name: &str) -> Arc<str> {
        if let Some(c) = self.channels.iter().find(|c| ***c == *name) {
            return Arc::clone(c);
        }
        let c: Arc<str> = Arc::from(name);
        if self.channels.len() < KEPT_CHANNELS {
            self.channels.push(Arc::clone(&c));
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_buffer_is_reused_once_nobody_holds_it() {
        let mut r = Recycler::default();
        let a = r.filled(b"first");
        let held = Arc::clone(&a);
        r.give(a);
        // Still held by a subscriber: another buffer is made.
        let b = r.filled(b"second");
        assert!(!Arc::ptr_eq(&b, &held));
        r.give(b);
        drop(held);
        let c = r.zeroed(3);
        assert_eq!(*c, [0, 0, 0]);
        r.give(c);
        assert_eq!(r.buffers.len(), 2, "both kept, neither lost");
    }

    #[test]
    fn the_tightest_free_buffer_is_taken_and_the_largest_grows() {
        let mut r = Recycler::default();
        let sizes = [10_000, 100, 1_000];
        let bufs: Vec<_> = sizes.iter().map(|&n| r.zeroed(n)).collect();
        let ptrs: Vec<*const Vec<u8>> = bufs.iter().map(Arc::as_ptr).collect();
        bufs.into_iter().for_each(|b| r.give(b));
        let small = r.filled(&[1; 50]);
        assert_eq!(Arc::as_ptr(&small), ptrs[1], "the 100-byte one");
        let mid = r.filled(&[1; 500]);
        assert_eq!(Arc::as_ptr(&mid), ptrs[2], "the 1000-byte one");
        let big = r.zeroed(20_000);
        assert_eq!(Arc::as_ptr(&big), ptrs[0], "none fits: the largest grows");
        assert_eq!(big.len(), 20_000);
    }

    #[test]
    fn names_are_shared_and_kept_up_to_the_limit() {
        let mut r = Recycler::default();
        let a = r.channel("CLOUD");
        assert!(Arc::ptr_eq(&a, &r.channel("CLOUD")));
        assert!(!Arc::ptr_eq(&a, &r.channel("DEPTH")));
        for k in 0..2 * KEPT_CHANNELS {
            assert_eq!(&*r.channel(&format!("C{k}")), format!("C{k}"));
        }
        assert_eq!(r.channels.len(), KEPT_CHANNELS);
        let beyond = format!("C{}", 2 * KEPT_CHANNELS - 1);
        assert!(!Arc::ptr_eq(&r.channel(&beyond), &r.channel(&beyond)));
    }

    #[test]
    fn no_more_than_the_kept_buffers_are_kept() {
        let mut r = Recycler::default();
        let held: Vec<_> = (0..2 * KEPT_BUFFERS).map(|k| r.filled(&[k as u8])).collect();
        for b in &held {
            r.give(Arc::clone(b));
        }
        assert_eq!(r.buffers.len(), KEPT_BUFFERS);
    }
}
