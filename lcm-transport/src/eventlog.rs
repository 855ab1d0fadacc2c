//! LCM event logs (as lcm-logger writes and lcm-logplayer reads them): records of a
//! big-endian header — sync word 0xEDA1DA01, event number (i64), timestamp in µs (i64),
//! channel length (i32), data length (i32) — then the channel (no NUL) and the data.

/// The sync word opening every record.
pub const SYNC: u32 = 0xEDA1_DA01;
/// Bytes of a record header.
pub const HEADER_LEN: usize = 28;
/// Longest channel name LCM allows.
pub const MAX_CHANNEL_LEN: usize = 255;

/// One logged message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// Sequence number in the log.
    pub event_number: i64,
    /// Receive time (µs since the epoch).
    pub timestamp_us: i64,
    /// Channel.
    pub channel: String,
    /// Message bytes.
    pub data: Vec<u8>,
}

/// A malformed log.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// A record does not start with the sync word.
    #[error("record at byte {offset}: bad sync word {found:#010x}")]
    BadSync {
        /// Where.
        offset: usize,
        /// What was there.
        found: u32,
    },
    /// A record is cut short.
    #[error("record at byte {offset}: truncated ({what})")]
    Truncated {
        /// Where.
        offset: usize,
        /// Which part.
        what: &'static str,
    },
    /// A length field is negative or too large.
    #[error("record at byte {offset}: bad {what} length {len}")]
    BadLength {
        /// Where.
        offset: usize,
        /// Which length.
        what: &'static str,
        /// Its value.
        len: i64,
    },
    /// A channel name that is not UTF-8.
    #[error("record at byte {offset}: channel is not UTF-8")]
    BadChannel {
        /// Where.
        offset: usize,
    },
}

fn be_i64(b: &[u8]) -> i64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[..8]);
    i64::from_be_bytes(a)
}

fn be_i32(b: &[u8]) -> i32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[..4]);
    i32::from_be_bytes(a)
}

/// Parses every record of a log held in memory.
pub fn parse(bytes: &[u8]) -> Result<Vec<Event>, LogError> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let offset = at;
        let head = bytes.get(at..at + HEADER_LEN).ok_or(LogError::Truncated {
            offset,
            what: "header",
        })?;
        let sync = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        if sync != SYNC {
            return Err(LogError::BadSync { offset, found: sync });
        }
        let (event_number, timestamp_us) = (be_i64(&head[4..]), be_i64(&head[12..]));
        let (clen, dlen) = (be_i32(&head[20..]), be_i32(&head[24..]));
        if clen < 0 || clen as usize > MAX_CHANNEL_LEN {
            return Err(LogError::BadLength {
                offset,
                what: "channel",
                len: i64::from(clen),
            });
        }
        if dlen < 0 {
            return Err(LogError::BadLength {
                offset,
                what: "data",
                len: i64::from(dlen),
            });
        }
        at += HEADER_LEN;
        let channel = bytes.get(at..at + clen as usize).ok_or(LogError::Truncated {
            offset,
            what: "channel",
        })?;
        let channel = std::str::from_utf8(channel)
            .map_err(|_| LogError::BadChannel { offset })?
            .to_owned();
        at += clen as usize;
        let data = bytes
            .get(at..at + dlen as usize)
            .ok_or(LogError::Truncated { offset, what: "data" })?
            .to_vec();
        at += dlen as usize;
        out.push(Event {
            event_number,
            timestamp_us,
            channel,
            data,
        });
    }
    Ok(out)
}

/// Appends one record.
pub fn write(event: &Event, w: &mut Vec<u8>) -> Result<(), LogError> {
    let bad = |what, len: usize| LogError::BadLength {
        offset: w.len(),
        what,
        len: len as i64,
    };
    if event.channel.len() > MAX_CHANNEL_LEN {
        return Err(bad("channel", event.channel.len()));
    }
    let dlen = i32::try_from(event.data.len()).map_err(|_| bad("data", event.data.len()))?;
    w.extend_from_slice(&SYNC.to_be_bytes());
    w.extend_from_slice(&event.event_number.to_be_bytes());
    w.extend_from_slice(&event.timestamp_us.to_be_bytes());
    w.extend_from_slice(&(event.channel.len() as i32).to_be_bytes());
    w.extend_from_slice(&dlen.to_be_bytes());
    w.extend_from_slice(event.channel.as_bytes());
    w.extend_from_slice(&event.data);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn the_lcm_logger_log_reads_back_and_rewrites_identically() {
        let path = format!(
            "{}/../../shared/reference/lcm/lcm-logger-written.lcmlog",
            env!("CARGO_MANIFEST_DIR")
        );
        let bytes = std::fs::read(path).unwrap();
        let events = parse(&bytes).unwrap();
        assert_eq!(events.len(), 2);
        assert_eq!(events[0].channel, "JOINT_CMD");
        assert_eq!(events[0].data.len(), 20);
        assert_eq!(events[0].data[..8], 0xc77a89abfd4c5ba6u64.to_be_bytes());
        assert_eq!(
            (events[1].channel.as_str(), events[1].data.as_slice()),
            ("GAIT", &[1u8, 2, 3][..])
        );
        assert_eq!((events[0].event_number, events[1].event_number), (0, 1));
        assert!(events[1].timestamp_us > events[0].timestamp_us);
        let mut again = Vec::new();
        for e in &events {
            write(e, &mut again).unwrap();
        }
        assert_eq!(again, bytes);
    }

    #[test]
    fn malformed_logs_are_named() {
        let mut w = Vec::new();
        write(
            &Event {
                event_number: 0,
                timestamp_us: 1,
                channel: "A".into(),
                data: vec![1, 2],
            },
            &mut w,
        )
        .unwrap();
        assert!(matches!(
            parse(&w[..w.len() - 1]),
            Err(LogError::Truncated { what: "data", .. })
        ));
        let mut bad = w.clone();
        bad[0] = 0;
        assert!(matches!(parse(&bad), Err(LogError::BadSync { offset: 0, .. })));
        let mut neg = w;
        neg[24..28].copy_from_slice(&(-5i32).to_be_bytes());
        assert!(matches!(
            parse(&neg),
            Err(LogError::BadLength {
                what: "data",
                len: -5,
                ..
            })
        ));
    }

    proptest! {
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let mut b = SYNC.to_be_bytes().to_vec();
            b.extend_from_slice(&bytes);
            let _ = parse(&b);
            let _ = parse(&bytes);
        }
    }
}
