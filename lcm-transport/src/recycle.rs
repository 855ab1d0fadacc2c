//! Message buffers and channel names kept from message to message, so that a steady
//! stream of messages is received and delivered without allocating.
//!
//! A buffer handed to the subscriptions (an `Arc` shared by their queues) comes back to its
//! [`Recycler`] at once and is taken again once every subscription has let go of it (the
//! recycler holds the only reference). Channel names are kept once each and shared.

use std::sync::Arc;

/// A message to deliver: its channel's shared name and its bytes in a recycled buffer.
pub type Delivery = (Arc<str>, Arc<Vec<u8>>);

/// Buffers kept for reuse at most; one beyond them is freed once nobody holds it.
pub const KEPT_BUFFERS: usize = 8;

/// Bytes of capacity the kept buffers hold at most together (64 MiB: thirteen 848×480
/// clouds); a buffer beyond it is freed once nobody holds it.
pub const KEPT_BYTES: usize = 64 << 20;

/// Channel names kept; a name beyond them is allocated for each message.
pub const KEPT_CHANNELS: usize = 64;

/// The buffers and channel names of one receiving thread (or one memq handle). A new one
/// (the default) holds nothing and has allocated nothing.
#[derive(Debug, Default)]
pub struct Recycler {
    buffers: Vec<Arc<Vec<u8>>>,
    channels: Vec<Arc<str>>,
}

/// Whether a buffer of `capacity` is too large to spend on `len` bytes while a new one
/// could be kept: a small message then does not take the buffer the next frame needs.
fn much_larger(capacity: usize, len: usize) -> bool {
    capacity > len.saturating_mul(4).saturating_add(64 << 10)
}

impl Recycler {
    /// An empty buffer nobody else holds, with room for `len` bytes: the free kept one that
    /// fits most tightly (not one much larger while another could still be kept), or a new
    /// one; when no other can be kept, the largest free one, grown.
    pub fn buffer(&mut self, len: usize) -> Arc<Vec<u8>> {
        match self.take(len) {
            Some(mut b) => {
                let v = Arc::make_mut(&mut b);
                v.clear();
                v.reserve(len);
                b
            }
            None => Arc::new(Vec::with_capacity(len)),
        }
    }

    /// A buffer holding `bytes`.
    pub fn filled(&mut self, bytes: &[u8]) -> Arc<Vec<u8>> {
        let mut b = self.buffer(bytes.len());
        Arc::make_mut(&mut b).extend_from_slice(bytes);
        b
    }

    /// A buffer of `len` zero bytes (a new one zeroed by the allocator, its pages touched
    /// only when written).
    pub fn zeroed(&mut self, len: usize) -> Arc<Vec<u8>> {
        match self.take(len) {
            Some(mut b) => {
                let v = Arc::make_mut(&mut b);
                v.clear();
                v.resize(len, 0);
                b
            }
            None => Arc::new(vec![0; len]),
        }
    }

    /// The kept buffer [`Recycler::buffer`] takes for `len` bytes, out of the kept ones.
    fn take(&mut self, len: usize) -> Option<Arc<Vec<u8>>> {
        let free = |b: &&Arc<Vec<u8>>| Arc::strong_count(b) == 1 && Arc::weak_count(b) == 0;
        let room = self.has_room(len);
        let fits = self
            .buffers
            .iter()
            .enumerate()
            .filter(|(_, b)| free(b) && b.capacity() >= len)
            .min_by_key(|(_, b)| b.capacity())
            .filter(|(_, b)| !(room && much_larger(b.capacity(), len)));
        let pick = match fits {
            Some(f) => Some(f),
            None if room => None,
            None => self
                .buffers
                .iter()
                .enumerate()
                .filter(|(_, b)| free(b))
                .max_by_key(|(_, b)| b.capacity()),
        };
        pick.map(|(i, _)| i).map(|i| self.buffers.swap_remove(i))
    }

    /// Whether a buffer of `capacity` more could be kept.
    fn has_room(&self, capacity: usize) -> bool {
        let kept: usize = self.buffers.iter().map(|b| b.capacity()).sum();
        self.buffers.len() < KEPT_BUFFERS && kept.saturating_add(capacity) <= KEPT_BYTES
    }

    /// Takes `b` back (it may still be held elsewhere: it is reused once it is not), when
    /// there is room for it.
    pub fn give(&mut self, b: Arc<Vec<u8>>) {
        if self.has_room(b.capacity()) {
            self.buffers.push(b);
        }
    }

    /// How many buffers are kept for reuse (free or still held elsewhere), at most
    /// [`KEPT_BUFFERS`]. A buffer handed out counts again once it is given back; one
    /// never given back (a partial message dropped) is gone from the count.
    pub fn kept(&self) -> usize {
        self.buffers.len()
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
        let first = Arc::as_ptr(&a);
        let held = Arc::clone(&a);
        r.give(a);
        // Still held by a subscriber: another buffer is made.
        let b = r.filled(b"second");
        assert!(!Arc::ptr_eq(&b, &held));
        r.give(b);
        drop(held);
        let c = r.zeroed(3);
        assert_eq!(
            (c.as_slice(), Arc::as_ptr(&c)),
            (&[0u8, 0, 0][..], first),
            "the first, let go, zeroed"
        );
        r.give(c);
        assert_eq!(r.kept(), 2, "both kept, neither lost");
    }

    #[test]
    fn the_tightest_free_buffer_is_taken_and_a_new_one_while_one_can_be_kept() {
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
        assert!(!ptrs.contains(&Arc::as_ptr(&big)), "none fits: a new one");
        assert_eq!(*big, vec![0; 20_000]);
    }

    #[test]
    fn a_small_message_takes_a_large_buffer_only_when_no_other_can_be_kept() {
        let mut r = Recycler::default();
        let frame = r.zeroed(1 << 20);
        let frame_ptr = Arc::as_ptr(&frame);
        r.give(frame);
        let small = r.filled(&[7; 100]);
        assert_ne!(
            Arc::as_ptr(&small),
            frame_ptr,
            "another buffer can be kept: a new one"
        );
        r.give(small);
        // Fill the other slots with buffers still held: now the frame's buffer is taken.
        let held: Vec<_> = (1..KEPT_BUFFERS).map(|_| r.filled(&[1; 10])).collect();
        assert!(held.iter().all(|b| !std::ptr::eq(Arc::as_ptr(b), frame_ptr)));
        held.iter().for_each(|b| r.give(Arc::clone(b)));
        assert_eq!(r.buffers.len(), KEPT_BUFFERS);
        let last = r.filled(&[7; 100]);
        assert_eq!(
            Arc::as_ptr(&last),
            frame_ptr,
            "no other can be kept: the frame's buffer"
        );
        r.give(last);
        // None fits and none can be kept: the largest free one grows.
        let grown = r.zeroed(2 << 20);
        assert_eq!((Arc::as_ptr(&grown), grown.len()), (frame_ptr, 2 << 20));
        assert!(grown.iter().all(|&b| b == 0), "grown and zeroed");
    }

    #[test]
    fn the_kept_bytes_are_bounded() {
        let mut r = Recycler::default();
        let (a, b) = (r.zeroed(KEPT_BYTES / 2 + 1), r.zeroed(KEPT_BYTES / 2 + 1));
        r.give(a);
        r.give(b);
        assert_eq!(r.buffers.len(), 1, "the second would pass {KEPT_BYTES} bytes");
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
