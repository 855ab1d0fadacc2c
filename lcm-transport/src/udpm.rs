//! The udpm wire format as liblcm 1.5.3 sends it, and reassembly.
//!
//! Short message (`LC02`): magic, sequence number (u32), channel + NUL, payload — used when
//! it fits one datagram of [`MAX_DATAGRAM`] bytes. Otherwise fragments (`LC03`): magic,
//! sequence number, message size (u32), fragment offset (u32), fragment number (u16),
//! fragment count (u16), then for fragment 0 the channel + NUL, then data. Reassembly
//! accepts fragments of any size in any order (macOS peers send 1423-byte ones), checks
//! every offset without overflow, and caps the bytes and partial messages it holds.

use std::sync::Arc;

use crate::recycle::{Delivery, Recycler};

/// Magic of a short message.
pub const MAGIC_SHORT: u32 = 0x4c43_3032;
/// Magic of a fragment.
pub const MAGIC_FRAGMENT: u32 = 0x4c43_3033;
/// Largest datagram liblcm sends.
pub const MAX_DATAGRAM: usize = 65_507;
const SHORT_HEADER: usize = 8;
const FRAGMENT_HEADER: usize = 20;
/// Longest channel name LCM allows.
pub const MAX_CHANNEL_LEN: usize = 255;

/// A datagram that is not LCM's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum UdpmError {
    /// Too short for its header.
    #[error("datagram of {len} bytes is shorter than its header")]
    Short {
        /// Its length.
        len: usize,
    },
    /// Unknown magic.
    #[error("bad magic {0:#010x}")]
    BadMagic(u32),
    /// No NUL after the channel, or the channel is too long or not UTF-8.
    #[error("bad channel name")]
    BadChannel,
    /// Fragment fields contradict each other.
    #[error("bad fragment: {0}")]
    BadFragment(&'static str),
    /// A message too large to send or to reassemble.
    #[error("message of {0} bytes is too large")]
    TooLarge(usize),
}

/// A parsed datagram.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Datagram<'a> {
    /// A whole message.
    Short {
        /// Sequence number.
        seq: u32,
        /// Channel.
        channel: &'a str,
        /// Message bytes.
        payload: &'a [u8],
    },
    /// One fragment of a message.
    Fragment {
        /// Sequence number.
        seq: u32,
        /// Size of the whole message's data.
        msg_size: u32,
        /// Where this fragment's data goes.
        offset: u32,
        /// Fragment number.
        index: u16,
        /// Number of fragments.
        count: u16,
        /// Channel (fragment 0 only).
        channel: Option<&'a str>,
        /// This fragment's data.
        data: &'a [u8],
    },
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn channel_at(b: &[u8]) -> Result<(&str, &[u8]), UdpmError> {
    let nul = b
        .iter()
        .take(MAX_CHANNEL_LEN + 1)
        .position(|&c| c == 0)
        .ok_or(UdpmError::BadChannel)?;
    let ch = std::str::from_utf8(&b[..nul]).map_err(|_| UdpmError::BadChannel)?;
    Ok((ch, &b[nul + 1..]))
}

/// Parses one datagram.
pub fn parse(d: &[u8]) -> Result<Datagram<'_>, UdpmError> {
    if d.len() < SHORT_HEADER {
        return Err(UdpmError::Short { len: d.len() });
    }
    match u32_at(d, 0) {
        MAGIC_SHORT => {
            let (channel, payload) = channel_at(&d[SHORT_HEADER..])?;
            Ok(Datagram::Short {
                seq: u32_at(d, 4),
                channel,
                payload,
            })
        }
        MAGIC_FRAGMENT => {
            if d.len() < FRAGMENT_HEADER {
                return Err(UdpmError::Short { len: d.len() });
            }
            let (msg_size, offset) = (u32_at(d, 8), u32_at(d, 12));
            let index = u16::from_be_bytes([d[16], d[17]]);
            let count = u16::from_be_bytes([d[18], d[19]]);
            if count == 0 || index >= count {
                return Err(UdpmError::BadFragment(
                    "fragment number outside the fragment count",
                ));
            }
            let rest = &d[FRAGMENT_HEADER..];
            let (channel, data) = if index == 0 {
                let (c, data) = channel_at(rest)?;
                (Some(c), data)
            } else {
                (None, rest)
            };
            let end = u64::from(offset) + data.len() as u64;
            if end > u64::from(msg_size) {
                return Err(UdpmError::BadFragment("data beyond the message size"));
            }
            Ok(Datagram::Fragment {
                seq: u32_at(d, 4),
                msg_size,
                offset,
                index,
                count,
                channel,
                data,
            })
        }
        other => Err(UdpmError::BadMagic(other)),
    }
}

/// The datagrams liblcm sends for one message.
pub fn encode(channel: &str, payload: &[u8], seq: u32) -> Result<Vec<Vec<u8>>, UdpmError> {
    let count = datagram_count(channel, payload)?;
    Ok((0..count)
        .map(|index| {
            let mut d = Vec::new();
            datagram_into(channel, payload, seq, index, count, &mut d);
            d
        })
        .collect())
}

/// How many datagrams liblcm sends for the message (1: a short one), or why it cannot.
pub fn datagram_count(channel: &str, payload: &[u8]) -> Result<u16, UdpmError> {
    if channel.len() > MAX_CHANNEL_LEN || channel.as_bytes().contains(&0) {
        return Err(UdpmError::BadChannel);
    }
    if SHORT_HEADER + channel.len() + 1 + payload.len() <= MAX_DATAGRAM {
        return Ok(1);
    }
    u32::try_from(payload.len()).map_err(|_| UdpmError::TooLarge(payload.len()))?;
    let count = 1 + (payload.len() - first_fragment_data(channel)).div_ceil(FRAGMENT_DATA);
    u16::try_from(count).map_err(|_| UdpmError::TooLarge(payload.len()))
}

/// Data bytes of every fragment after the first.
const FRAGMENT_DATA: usize = MAX_DATAGRAM - FRAGMENT_HEADER;

/// Data bytes of the first fragment, which also carries the channel.
fn first_fragment_data(channel: &str) -> usize {
    FRAGMENT_DATA - channel.len() - 1
}

/// Datagram `index` of the `count` ([`datagram_count`]) that send the message, into `d`
/// (cleared first, its buffer kept).
pub fn datagram_into(channel: &str, payload: &[u8], seq: u32, index: u16, count: u16, d: &mut Vec<u8>) {
    d.clear();
    if count == 1 {
        d.extend_from_slice(&MAGIC_SHORT.to_be_bytes());
        d.extend_from_slice(&seq.to_be_bytes());
        d.extend_from_slice(channel.as_bytes());
        d.push(0);
        d.extend_from_slice(payload);
        return;
    }
    let first = first_fragment_data(channel);
    let offset = match index {
        0 => 0,
        k => first + usize::from(k - 1) * FRAGMENT_DATA,
    }
    .min(payload.len());
    let take = if index == 0 { first } else { FRAGMENT_DATA }.min(payload.len() - offset);
    d.extend_from_slice(&MAGIC_FRAGMENT.to_be_bytes());
    d.extend_from_slice(&seq.to_be_bytes());
    d.extend_from_slice(&(payload.len() as u32).to_be_bytes());
    d.extend_from_slice(&(offset as u32).to_be_bytes());
    d.extend_from_slice(&index.to_be_bytes());
    d.extend_from_slice(&count.to_be_bytes());
    if index == 0 {
        d.extend_from_slice(channel.as_bytes());
        d.push(0);
    }
    d.extend_from_slice(&payload[offset..offset + take]);
}

/// Limits of a [`Reassembler`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest message accepted (bytes).
    pub max_message: usize,
    /// Most messages being reassembled at once; the oldest is dropped beyond it.
    pub max_partial: usize,
    /// Most bytes held in partial messages.
    pub max_buffered: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_message: 64 << 20,
            max_partial: 16,
            max_buffered: 256 << 20,
        }
    }
}

struct Partial {
    seq: u32,
    channel: Option<Arc<str>>,
    data: Arc<Vec<u8>>,
    seen: Vec<bool>,
    received: usize,
    count: u16,
    order: u64,
}

/// Counters of a [`Reassembler`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// Messages completed.
    pub completed: u64,
    /// Partial messages dropped (over a limit, or superseded).
    pub dropped: u64,
    /// Fragments that contradicted their message.
    pub malformed: u64,
}

/// Reassembles fragmented messages from one sender. Its partial messages are a short list
/// (at most [`Limits::max_partial`]), and their buffers come from and go back to a
/// [`Recycler`], so that a steady stream of messages allocates nothing.
#[derive(Default)]
pub struct Reassembler {
    limits: Limits,
    partial: Vec<Partial>,
    /// The `seen` flags of partial messages gone, for the next ones.
    spare_seen: Vec<Vec<bool>>,
    buffered: usize,
    clock: u64,
    /// What happened so far.
    pub counters: Counters,
}

impl Reassembler {
    /// A reassembler with `limits`.
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            ..Self::default()
        }
    }

    /// Drops the partial message `seq`, if any (not counted as a loss).
    pub fn forget(&mut self, seq: u32) {
        if let Some(i) = self.find(seq) {
            self.remove(i);
        }
    }

    /// Drops the partial messages older than `seq` (each counted as dropped). A sender
    /// sends a message's datagrams back to back (liblcm and this crate publish a message
    /// under the handle's lock), so once a newer message of the same sender is delivered
    /// (or, by [`crate::socket::Receiver`], skipped unwanted), an older one still partial
    /// has lost a fragment: it would otherwise hold its buffer
    /// until [`Limits`] push it out (16 partial frames, 74 MB of 848×480 clouds).
    /// Sequence numbers wrap: older is behind `seq` by less than half their range.
    pub fn supersede(&mut self, seq: u32) {
        let mut i = 0;
        while i < self.partial.len() {
            if (seq.wrapping_sub(self.partial[i].seq) as i32) > 0 {
                self.remove(i);
                self.counters.dropped += 1;
            } else {
                i += 1;
            }
        }
    }

    /// Messages being reassembled now.
    pub fn pending(&self) -> usize {
        self.partial.len()
    }

    fn find(&self, seq: u32) -> Option<usize> {
        self.partial.iter().position(|p| p.seq == seq)
    }

    /// Removes partial `i`, keeping its flags; its data goes with it.
    fn remove(&mut self, i: usize) -> Partial {
        let mut p = self.partial.swap_remove(i);
        self.buffered -= p.data.len();
        if self.spare_seen.len() < self.limits.max_partial {
            self.spare_seen.push(std::mem::take(&mut p.seen));
        }
        p
    }

    /// Drops the oldest partial message (its buffer freed: a dropped message's claimed
    /// size is not kept).
    fn drop_oldest(&mut self) {
        let oldest = (0..self.partial.len()).min_by_key(|&i| self.partial[i].order);
        if let Some(i) = oldest {
            self.remove(i);
            self.counters.dropped += 1;
        }
    }

    /// Feeds one parsed datagram; returns `(channel, payload)` when a message completes.
    pub fn push(&mut self, d: Datagram<'_>) -> Option<(String, Vec<u8>)> {
        self.push_into(d, &mut Recycler::default())
            .map(|(c, data)| (c.to_string(), Arc::unwrap_or_clone(data)))
    }

    /// [`Reassembler::push`] with the buffers and channel names of `recycler`: a message
    /// completed is handed over in one of its buffers (give it back when delivered). The
    /// buffers of partial messages dropped are freed, so that what a fragment only claims
    /// is never kept.
    pub fn push_into(&mut self, d: Datagram<'_>, recycler: &mut Recycler) -> Option<Delivery> {
        let (seq, msg_size, offset, index, count, channel, data) = match d {
            Datagram::Short {
                seq,
                channel,
                payload,
            } => {
                self.supersede(seq);
                return Some((recycler.channel(channel), recycler.filled(payload)));
            }
            Datagram::Fragment {
                seq,
                msg_size,
                offset,
                index,
                count,
                channel,
                data,
            } => (
                seq,
                msg_size as usize,
                offset as usize,
                index,
                count,
                channel,
                data,
            ),
        };
        if msg_size > self.limits.max_message {
            self.counters.dropped += 1;
            return None;
        }
        self.clock += 1;
        if let Some(i) = self.find(seq)
            && (self.partial[i].data.len() != msg_size || self.partial[i].count != count)
        {
            // A new message reusing the sequence number: the old one is lost.
            self.remove(i);
            self.counters.dropped += 1;
        }
        let i = match self.find(seq) {
            Some(i) => i,
            None => {
                while !self.partial.is_empty()
                    && (self.partial.len() >= self.limits.max_partial
                        || self.buffered + msg_size > self.limits.max_buffered)
                {
                    self.drop_oldest();
                }
                if self.limits.max_partial == 0 || self.buffered + msg_size > self.limits.max_buffered {
                    self.counters.dropped += 1;
                    return None;
                }
                self.buffered += msg_size;
                let mut seen = self.spare_seen.pop().unwrap_or_default();
                seen.clear();
                seen.resize(usize::from(count), false);
                self.partial.push(Partial {
                    seq,
                    channel: None,
                    data: recycler.zeroed(msg_size),
                    seen,
                    received: 0,
                    count,
                    order: self.clock,
                });
                self.partial.len() - 1
            }
        };
        let p = &mut self.partial[i];
        let end = offset.checked_add(data.len())?;
        if end > p.data.len() {
            self.counters.malformed += 1;
            return None;
        }
        if !p.seen[usize::from(index)] {
            p.seen[usize::from(index)] = true;
            Arc::make_mut(&mut p.data)[offset..end].copy_from_slice(data);
            p.received += data.len();
        }
        if let Some(c) = channel
            && p.channel.as_deref() != Some(c)
        {
            p.channel = Some(recycler.channel(c));
        }
        if p.received == p.data.len() && p.seen.iter().all(|&s| s) {
            let done = self.remove(i);
            self.counters.completed += 1;
            self.supersede(seq);
            return match done.channel {
                Some(c) => Some((c, done.data)),
                None => {
                    recycler.give(done.data);
                    None
                }
            };
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn capture() -> Vec<serde_json::Value> {
        let p = format!(
            "{}/../../shared/reference/lcm/udpm_capture.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(p).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v.as_array()
            .cloned()
            .or_else(|| v["datagrams"].as_array().cloned())
            .unwrap_or_default()
    }

    fn hex(s: &str) -> Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    /// The payloads liblcm sent in the capture: a header_t, 65495 and 65496 zero-filled
    /// bytes, 153600 bytes counting up mod 256, and the self test.
    #[test]
    fn our_datagrams_start_like_liblcm_and_have_its_sizes() {
        let header = hex("c77a89abfd4c5ba6000000000000002a00000007");
        let counting: Vec<u8> = (0..153_600u32).map(|i| i as u8).collect();
        let cases: [(&str, Vec<u8>, u32); 5] = [
            ("JOINT_CMD", header, 0),
            ("BIG", vec![0; 65_495], 1),
            ("BIG", vec![0; 65_496], 2),
            ("BIG", counting, 3),
            ("LCM_SELF_TEST", b"lcm self test".to_vec(), 4),
        ];
        let mut ours = Vec::new();
        for (ch, payload, seq) in &cases {
            ours.extend(encode(ch, payload, *seq).unwrap());
        }
        let theirs = capture();
        assert_eq!(ours.len(), theirs.len());
        for (o, t) in ours.iter().zip(&theirs) {
            assert_eq!(o.len() as u64, t["dgram_len"].as_u64().unwrap(), "{t}");
            let first = hex(t["first_bytes"].as_str().unwrap());
            assert_eq!(&o[..first.len()], first.as_slice(), "{t}");
        }
        // And they reassemble into the payloads, in any order.
        let mut r = Reassembler::default();
        let mut got = Vec::new();
        for d in ours.iter().rev() {
            if let Some(m) = r.push(parse(d).unwrap()) {
                got.push(m);
            }
        }
        got.reverse();
        assert_eq!(got.len(), 5);
        for ((ch, payload, _), (gch, gpayload)) in cases.iter().zip(&got) {
            assert_eq!((ch, payload), (&gch.as_str(), gpayload));
        }
    }

    #[test]
    fn overflowing_offsets_and_contradictions_are_rejected() {
        let mut d = encode("C", &vec![7; 70_000], 9).unwrap().remove(1);
        d[12..16].copy_from_slice(&u32::MAX.to_be_bytes());
        assert!(matches!(parse(&d), Err(UdpmError::BadFragment(_))));
        let mut e = encode("C", &vec![7; 70_000], 9).unwrap().remove(1);
        e[16..18].copy_from_slice(&5u16.to_be_bytes());
        assert!(matches!(parse(&e), Err(UdpmError::BadFragment(_))));
        assert!(matches!(parse(b"LC02\0\0\0\0abc"), Err(UdpmError::BadChannel)));
        assert!(matches!(parse(b"XXXX\0\0\0\0"), Err(UdpmError::BadMagic(_))));
    }

    #[test]
    fn limits_drop_the_oldest_partial() {
        let mut r = Reassembler::new(Limits {
            max_message: 1 << 20,
            max_partial: 2,
            max_buffered: 1 << 20,
        });
        let msgs: Vec<Vec<Vec<u8>>> = (0..3)
            .map(|s| encode("C", &vec![s as u8; 70_000], s).unwrap())
            .collect();
        for m in &msgs {
            assert!(r.push(parse(&m[0]).unwrap()).is_none());
        }
        assert_eq!(r.counters.dropped, 1);
        assert!(
            r.push(parse(&msgs[0][1]).unwrap()).is_none(),
            "message 0 was dropped"
        );
        assert_eq!(
            r.push(parse(&msgs[2][1]).unwrap()).map(|m| m.1.len()),
            Some(70_000)
        );
    }

    #[test]
    fn a_newer_message_delivered_drops_the_older_partials() {
        let mut r = Reassembler::default();
        let frame = |seq: u32| encode("C", &vec![seq as u8; 70_000], seq).unwrap();
        // Message 5 loses its second fragment; 6 starts, interleaved, and stays partial.
        let (five, six, seven) = (frame(5), frame(6), frame(7));
        assert!(r.push(parse(&five[0]).unwrap()).is_none());
        assert!(r.push(parse(&six[0]).unwrap()).is_none());
        assert_eq!(
            (r.pending(), r.counters.dropped),
            (2, 0),
            "nothing newer delivered yet"
        );
        // 7 completes: 5 and 6 are lost.
        assert!(r.push(parse(&seven[0]).unwrap()).is_none());
        assert_eq!(r.push(parse(&seven[1]).unwrap()).map(|m| m.1.len()), Some(70_000));
        assert_eq!((r.pending(), r.counters.dropped), (0, 2));
        // A partial newer than the message delivered stays; a short newer one drops it.
        let (nine, eight) = (frame(9), encode("C", &[1; 10], 8).unwrap());
        assert!(r.push(parse(&nine[0]).unwrap()).is_none());
        assert!(r.push(parse(&eight[0]).unwrap()).is_some());
        assert_eq!(r.pending(), 1, "9 is newer than 8");
        let ten = encode("C", &[1; 10], 10).unwrap();
        assert!(r.push(parse(&ten[0]).unwrap()).is_some());
        assert_eq!((r.pending(), r.counters.dropped), (0, 3));
        // Across the wrap of the sequence numbers.
        let last = frame(u32::MAX);
        assert!(r.push(parse(&last[0]).unwrap()).is_none());
        let zero = encode("C", &[1; 10], 0).unwrap();
        assert!(r.push(parse(&zero[0]).unwrap()).is_some());
        assert_eq!((r.pending(), r.counters.dropped), (0, 4));
    }

    #[test]
    fn no_partial_allowed_drops_every_fragmented_message() {
        let mut r = Reassembler::new(Limits {
            max_partial: 0,
            ..Limits::default()
        });
        let m = encode("C", &[7; 70_000], 1).unwrap();
        assert!(m.iter().all(|d| r.push(parse(d).unwrap()).is_none()));
        assert_eq!((r.pending(), r.counters.dropped), (0, 2));
        let short = encode("C", &[7; 10], 2).unwrap();
        assert_eq!(r.push(parse(&short[0]).unwrap()), Some(("C".into(), vec![7; 10])));
    }

    #[test]
    fn a_completed_message_comes_in_the_buffer_given_back() {
        let mut recycler = Recycler::default();
        let mut r = Reassembler::default();
        let (first, second) = (
            encode("C", &[1; 70_000], 1).unwrap(),
            encode("D", &[2; 90_000], 2).unwrap(),
        );
        let deliver = |m: &[Vec<u8>], r: &mut Reassembler, recycler: &mut Recycler| {
            let got: Vec<_> = m
                .iter()
                .filter_map(|d| r.push_into(parse(d).unwrap(), recycler))
                .collect();
            assert_eq!(got.len(), 1);
            got.into_iter().next().unwrap()
        };
        let (channel, data) = deliver(&second, &mut r, &mut recycler);
        assert_eq!((&*channel, data.as_slice()), ("D", &[2; 90_000][..]));
        let ptr = Arc::as_ptr(&data);
        recycler.give(data);
        let (channel, data) = deliver(&first, &mut r, &mut recycler);
        assert_eq!((&*channel, Arc::as_ptr(&data)), ("C", ptr));
        assert_eq!(data.as_slice(), &[1; 70_000][..]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Fragments of any size (like macOS's 1423-byte ones) in any order reassemble.
        #[test]
        fn any_fragment_size_in_any_order(len in 1usize..20_000, frag in 1usize..5_000, seed in any::<u64>()) {
            let payload: Vec<u8> = (0..len).map(|i| (i * 31) as u8).collect();
            let count = len.div_ceil(frag);
            let mut datagrams: Vec<Vec<u8>> = (0..count).map(|i| {
                let (a, b) = (i * frag, ((i + 1) * frag).min(len));
                let mut d = MAGIC_FRAGMENT.to_be_bytes().to_vec();
                d.extend_from_slice(&7u32.to_be_bytes());
                d.extend_from_slice(&(len as u32).to_be_bytes());
                d.extend_from_slice(&(a as u32).to_be_bytes());
                d.extend_from_slice(&(i as u16).to_be_bytes());
                d.extend_from_slice(&(count as u16).to_be_bytes());
                if i == 0 { d.extend_from_slice(b"CH\0"); }
                d.extend_from_slice(&payload[a..b]);
                d
            }).collect();
            // Deterministic shuffle.
            let mut s = seed | 1;
            for i in (1..datagrams.len()).rev() {
                s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                datagrams.swap(i, (s % (i as u64 + 1)) as usize);
            }
            let mut r = Reassembler::default();
            let mut out = None;
            for d in &datagrams {
                if let Some(m) = r.push(parse(d).unwrap()) { out = Some(m); }
            }
            prop_assert_eq!(out, Some(("CH".to_owned(), payload)));
        }

        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..100), magic in prop_oneof![Just(MAGIC_SHORT), Just(MAGIC_FRAGMENT)]) {
            let mut d = magic.to_be_bytes().to_vec();
            d.extend_from_slice(&bytes);
            let mut r = Reassembler::default();
            if let Ok(p) = parse(&d) { let _ = r.push(p); }
        }
    }
}
