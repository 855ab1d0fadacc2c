//! Message buffers and channel names kept from message to message, so that a steady
//! stream of messages is received and delivered without allocating.
//!
//! A buffer handed to the subscriptions (an `Arc` shared by their queues) comes back to its
//! [`Recycler`] at once and is taken again once every subscription has let go of it (the
//! recycler holds the only reference). Channel names are kept once each and shared.

use std::sync::Arc;

/// A message to deliver: its channel's shared name and its bytes in a recycled buffer.
pub type Delivery = (Arc<str>, Arc<Vec<u8>>);

/// Buffers kept for reuse at most; one beyond them is freed once nobody holds it. (A
/// node's three frame buffers and its small messages held at once, with room to spare: a
/// buffer out for reassembly is not counted while it is out, and one coming back to a
/// full pool makes room only by a free one much smaller than itself.)
pub const KEPT_BUFFERS: usize = 16;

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

/// Whether `capacity` is much larger than `len`: a buffer of `capacity` is not spent on a
/// message of `len` bytes (a small message does not take the buffer the next frame needs),
/// and a free one of `len` gives up its place in a full pool to one of `capacity`.
fn much_larger(capacity: usize, len: usize) -> bool {
    capacity > len.saturating_mul(4).saturating_add(64 << 10)
}

/// Whether nobody but the pool holds `b`.
fn is_free(b: &Arc<Vec<u8>>) -> bool {
    Arc::strong_count(b) == 1 && Arc::weak_count(b) == 0
}

impl Recycler {
    /// An empty buffer nobody else holds, with room for `len` bytes: the free kept one that
    /// fits most tightly but is not much larger (a small message never takes the buffer
    /// the next frame needs), or a new one; when none fits and no other can be kept, the
    /// largest free one, grown.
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
        let free = |b: &&Arc<Vec<u8>>| is_free(b);
        let fits = self
            .buffers
            .iter()
            .enumerate()
            .filter(|(_, b)| free(b) && b.capacity() >= len)
            .min_by_key(|(_, b)| b.capacity());
        let pick = match fits {
            // Much larger: a new buffer (kept if there is room, freed after use if not), so
            // that small messages never turn the frames' buffers into theirs and the frames
            // grow the small ones, one by one, into more frame buffers than frames held.
            Some((_, b)) if much_larger(b.capacity(), len) => None,
            Some(f) => Some(f),
            None if self.has_room(len) => None,
            None => self
                .buffers
                .iter()
                .enumerate()
                .filter(|(_, b)| free(b))
                .max_by_key(|(_, b)| b.capacity()),
        };
        pick.map(|(i, _)| i).map(|i| self.buffers.swap_remove(i))
    }

    /// Makes sure `count` of the kept buffers (free or held) have room for `len` bytes:
    /// free kept ones of at least half that grow (so a frame a little larger than the last does
    /// not leave their buffers kept beside new ones), and the missing ones are made, in
    /// place of free much smaller ones when the pool is full, as far as [`KEPT_BUFFERS`]
    /// and [`KEPT_BYTES`] allow. Their pages are written, so that the memory of the most
    /// messages ever held at once is taken at the start of a stream rather than when that
    /// first happens. How many kept buffers have room for `len` bytes.
    #[allow(
        clippy::slow_vector_initialization,
        reason = "the pages must be written: `vec![0; len]` maps zero pages lazily"
    )]
    pub fn reserve(&mut self, count: usize, len: usize) -> usize {
        let written = |v: &mut Vec<u8>| {
            v.clear();
            v.reserve_exact(len);
            v.resize(len, 0);
            v.clear();
        };
        let mut have = self.buffers.iter().filter(|b| b.capacity() >= len).count();
        let mut kept: usize = self.buffers.iter().map(|b| b.capacity()).sum();
        for b in &mut self.buffers {
            let cap = b.capacity();
            if have >= count {
                break;
            }
            let grows = cap < len && cap >= len / 2 && kept - cap + len <= KEPT_BYTES;
            if let Some(v) = Arc::get_mut(b).filter(|_| grows) {
                written(v);
                (kept, have) = (kept - cap + v.capacity(), have + 1);
            }
        }
        while have < count {
            if !self.has_room(len) {
                match self.evictable(len) {
                    Some(i) => drop(self.buffers.swap_remove(i)),
                    None => break,
                }
            }
            let mut v = Vec::new();
            written(&mut v);
            self.buffers.push(Arc::new(v));
            have += 1;
        }
        have
    }

    /// Whether a buffer of `capacity` more could be kept.
    fn has_room(&self, capacity: usize) -> bool {
        let kept: usize = self.buffers.iter().map(|b| b.capacity()).sum();
        self.buffers.len() < KEPT_BUFFERS && kept.saturating_add(capacity) <= KEPT_BYTES
    }

    /// In a full pool, the free kept buffer much smaller than `capacity` whose place would
    /// let a buffer of `capacity` be kept (by count and by bytes), the smallest: a small
    /// buffer is cheap to make again, a frame's is not.
    fn evictable(&self, capacity: usize) -> Option<usize> {
        if self.buffers.len() < KEPT_BUFFERS {
            return None;
        }
        let kept: usize = self.buffers.iter().map(|b| b.capacity()).sum();
        (self.buffers.iter().enumerate())
            .filter(|(_, k)| is_free(k) && much_larger(capacity, k.capacity()))
            .min_by_key(|(_, k)| k.capacity())
            .filter(|(_, k)| (kept - k.capacity()).saturating_add(capacity) <= KEPT_BYTES)
            .map(|(i, _)| i)
    }

    /// Takes `b` back (it may still be held elsewhere: it is reused once it is not), when
    /// there is room for it: in a full pool, in place of a free much smaller one (a frame's
    /// buffer coming back from reassembly is kept for the next frame).
    pub fn give(&mut self, b: Arc<Vec<u8>>) {
        if let Some(i) = self.evictable(b.capacity()) {
            self.buffers.swap_remove(i);
        }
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
    fn a_small_message_never_takes_a_frame_buffer() {
        let mut r = Recycler::default();
        let frame = r.zeroed(1 << 20);
        let frame_ptr = Arc::as_ptr(&frame);
        r.give(frame);
        let small = r.filled(&[7; 100]);
        assert_ne!(Arc::as_ptr(&small), frame_ptr, "a new one, kept");
        r.give(small);
        // Fill the other slots with buffers still held: a small message still gets a new
        // buffer, which is not kept, and the frame's stays a frame's.
        let held: Vec<_> = (2..KEPT_BUFFERS).map(|_| r.filled(&[1; 10])).collect();
        held.iter().for_each(|b| r.give(Arc::clone(b)));
        let held_small = r.filled(&[1; 10]);
        r.give(Arc::clone(&held_small));
        assert_eq!(r.kept(), KEPT_BUFFERS);
        let last = r.filled(&[7; 100]);
        assert_ne!(Arc::as_ptr(&last), frame_ptr, "the frame's buffer is not taken");
        r.give(last);
        assert_eq!(r.kept(), KEPT_BUFFERS, "the new one was not kept");
        assert!(r.buffers.iter().any(|b| std::ptr::eq(Arc::as_ptr(b), frame_ptr)));
        // A frame takes the frame's buffer.
        let next = r.zeroed(1 << 20);
        assert_eq!(Arc::as_ptr(&next), frame_ptr);
        r.give(next);
        // None fits and none can be kept: the largest free one grows.
        let grown = r.zeroed(2 << 20);
        assert_eq!((Arc::as_ptr(&grown), grown.len()), (frame_ptr, 2 << 20));
        assert!(grown.iter().all(|&b| b == 0), "grown and zeroed");
    }

    #[test]
    fn a_frame_buffer_coming_back_to_a_full_pool_takes_a_small_ones_place() {
        let mut r = Recycler::default();
        let frame = r.zeroed(1 << 20);
        let frame_ptr = Arc::as_ptr(&frame);
        // While the frame's buffer is out (a frame being reassembled), small messages fill
        // the pool; one of them is held.
        let small: Vec<_> = (0..KEPT_BUFFERS).map(|_| r.filled(&[1; 10])).collect();
        small.iter().for_each(|b| r.give(Arc::clone(b)));
        let held = small[0].clone();
        drop(small);
        assert_eq!(r.kept(), KEPT_BUFFERS);
        r.give(frame);
        assert_eq!(r.kept(), KEPT_BUFFERS);
        assert!(
            r.buffers.iter().any(|b| std::ptr::eq(Arc::as_ptr(b), frame_ptr)),
            "kept"
        );
        assert!(
            r.buffers.iter().any(|b| Arc::ptr_eq(b, &held)),
            "the held one stays"
        );
        // One the bytes' bound would refuse anyway takes no small one's place.
        let huge = Arc::new(Vec::with_capacity(KEPT_BYTES + 1));
        r.give(huge);
        assert_eq!(r.kept(), KEPT_BUFFERS);
        assert!(r.buffers.iter().all(|b| b.capacity() <= 1 << 20));
        assert_eq!(
            r.buffers.iter().filter(|b| b.capacity() < 1 << 20).count(),
            KEPT_BUFFERS - 1
        );
        // A small one coming back to a full pool takes no place.
        let extra = Arc::new(Vec::with_capacity(10));
        r.give(Arc::clone(&extra));
        assert!(!r.buffers.iter().any(|b| Arc::ptr_eq(b, &extra)));
        assert_eq!(r.kept(), KEPT_BUFFERS);
    }

    #[test]
    fn reserved_buffers_are_made_written_and_then_taken() {
        let mut r = Recycler::default();
        let small = r.filled(&[1; 10]);
        r.give(small);
        let held = r.zeroed(5000);
        r.give(Arc::clone(&held));
        // One held already fits: two more are made.
        assert_eq!(r.reserve(3, 4000), 3);
        assert_eq!(r.kept(), 4);
        assert_eq!(r.reserve(3, 4000), 3, "nothing more to make");
        assert_eq!(r.kept(), 4);
        let reserved: Vec<*const Vec<u8>> = r
            .buffers
            .iter()
            .filter(|b| b.capacity() >= 4000 && !Arc::ptr_eq(b, &held))
            .map(Arc::as_ptr)
            .collect();
        assert_eq!(reserved.len(), 2);
        // Two frames while the first is held: both in the reserved buffers.
        let (a, b) = (r.zeroed(4000), r.zeroed(3500));
        assert!(reserved.contains(&Arc::as_ptr(&a)) && reserved.contains(&Arc::as_ptr(&b)));
        assert!(a.iter().all(|&v| v == 0) && b.len() == 3500);
        r.give(a);
        r.give(b);
        assert_eq!(r.kept(), 4);
        // A frame a little larger: the free reserved ones grow in place, none is added.
        drop(held);
        assert_eq!(r.reserve(3, 6000), 3);
        assert_eq!(r.kept(), 4, "grown, not added");
        assert_eq!(r.buffers.iter().filter(|b| b.capacity() >= 6000).count(), 3);
        // Bounded as any kept buffer: by count and by bytes.
        assert_eq!(r.reserve(2 * KEPT_BUFFERS, 10), KEPT_BUFFERS);
        assert_eq!(r.kept(), KEPT_BUFFERS);
        assert_eq!(Recycler::default().reserve(3, KEPT_BYTES / 2 + 1), 1);
        // A pool full of small free buffers: a frame's takes a small one's place.
        let mut full = Recycler::default();
        assert_eq!(full.reserve(KEPT_BUFFERS, 10), KEPT_BUFFERS);
        assert_eq!(full.reserve(1, 1 << 20), 1);
        assert_eq!(full.kept(), KEPT_BUFFERS);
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
