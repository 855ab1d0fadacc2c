//! The LCM wire format: big-endian primitives, strings as int32 length (with the NUL) +
//! bytes + NUL, booleans as one byte 0/1, a message as its 8-byte fingerprint + body.
//! Decoding never panics and never allocates more than the remaining bytes can hold.

/// What can be wrong with bytes that claim to be a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// The fingerprint is another type's.
    #[error("wrong fingerprint for {type_name}: got {got:#018x}, expected {expected:#018x}")]
    WrongFingerprint {
        /// The expected type.
        type_name: &'static str,
        /// Found.
        got: u64,
        /// Expected.
        expected: u64,
    },
    /// The data ends before the message does.
    #[error("truncated: {field} needs {needed} more bytes, {remaining} remain")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Bytes it needs.
        needed: usize,
        /// Bytes left.
        remaining: usize,
    },
    /// A boolean byte other than 0 or 1.
    #[error("{field}: boolean byte {value}, expected 0 or 1")]
    BadBool {
        /// The field.
        field: &'static str,
        /// The byte.
        value: u8,
    },
    /// A string without its NUL, or not UTF-8.
    #[error("{field}: {reason}")]
    BadString {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// A negative array length.
    #[error("{field}: negative length {value}")]
    NegativeLength {
        /// The length field.
        field: &'static str,
        /// Its value.
        value: i64,
    },
    /// Bytes left after the message.
    #[error("{extra} bytes after the end of the message")]
    TrailingBytes {
        /// How many.
        extra: usize,
    },
}

/// What can be wrong with a message to encode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// An array's length disagrees with its length field or fixed size.
    #[error("{field}: {len} elements, but the size says {expected}")]
    LengthMismatch {
        /// The array.
        field: &'static str,
        /// Elements present.
        len: usize,
        /// Elements declared.
        expected: i64,
    },
    /// A string holds a NUL byte, which the wire format cannot carry.
    #[error("{field}: string contains a NUL byte")]
    NulInString {
        /// The field.
        field: &'static str,
    },
}

/// A reader over a message body.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// Reads from the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], DecodeError> {
        if n > self.remaining() {
            return Err(DecodeError::Truncated {
                field,
                needed: n,
                remaining: self.remaining(),
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], DecodeError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, field)?);
        Ok(a)
    }

    /// An `int8_t`.
    pub fn i8(&mut self, f: &'static str) -> Result<i8, DecodeError> {
        Ok(i8::from_be_bytes(self.array(f)?))
    }
    /// A `byte`.
    pub fn u8(&mut self, f: &'static str) -> Result<u8, DecodeError> {
        Ok(u8::from_be_bytes(self.array(f)?))
    }
    /// An `int16_t`.
    pub fn i16(&mut self, f: &'static str) -> Result<i16, DecodeError> {
        Ok(i16::from_be_bytes(self.array(f)?))
    }
    /// An `int32_t`.
    pub fn i32(&mut self, f: &'static str) -> Result<i32, DecodeError> {
        Ok(i32::from_be_bytes(self.array(f)?))
    }
    /// An `int64_t`.
    pub fn i64(&mut self, f: &'static str) -> Result<i64, DecodeError> {
        Ok(i64::from_be_bytes(self.array(f)?))
    }
    /// A `float`.
    pub fn f32(&mut self, f: &'static str) -> Result<f32, DecodeError> {
        Ok(f32::from_be_bytes(self.array(f)?))
    }
    /// A `double`.
    pub fn f64(&mut self, f: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_be_bytes(self.array(f)?))
    }
    /// A `boolean`.
    pub fn bool(&mut self, field: &'static str) -> Result<bool, DecodeError> {
        match self.u8(field)? {
            0 => Ok(false),
            1 => Ok(true),
            value => Err(DecodeError::BadBool { field, value }),
        }
    }
    /// A `string`.
    pub fn string(&mut self, field: &'static str) -> Result<String, DecodeError> {
        self.str(field).map(str::to_owned)
    }

    /// A `string` into `out` (its buffer kept).
    pub fn string_into(&mut self, out: &mut String, field: &'static str) -> Result<(), DecodeError> {
        let text = self.str(field)?;
        out.clear();
        out.push_str(text);
        Ok(())
    }

    fn str(&mut self, field: &'static str) -> Result<&'a str, DecodeError> {
        let len = self.i32(field)?;
        if len < 1 {
            return Err(DecodeError::BadString {
                field,
                reason: "length without its terminating NUL",
            });
        }
        let bytes = self.take(len as usize, field)?;
        let (text, nul) = bytes.split_at(bytes.len() - 1);
        if nul != [0] {
            return Err(DecodeError::BadString {
                field,
                reason: "unterminated string",
            });
        }
        // C and C++ peers read a string up to its first NUL: a NUL inside would make them
        // see another string than Python and Rust do, and it could not be re-encoded.
        if text.contains(&0) {
            return Err(DecodeError::BadString {
                field,
                reason: "NUL inside the string",
            });
        }
        std::str::from_utf8(text).map_err(|_| DecodeError::BadString {
            field,
            reason: "not UTF-8",
        })
    }
    /// An array length read from a field's value: negative is an error, and it may not
    /// exceed what the remaining bytes can hold at `min_elem` bytes per element. Elements
    /// that encode to nothing (rows of a zero-length inner dimension) are allowed up to
    /// [`ZERO_WIDTH_ROWS`] or one per remaining byte, whichever is more.
    pub fn count(&mut self, field: &'static str, value: i64, min_elem: usize) -> Result<usize, DecodeError> {
        if value < 0 {
            return Err(DecodeError::NegativeLength { field, value });
        }
        let n = value as u64;
        let cap = self
            .remaining()
            .checked_div(min_elem)
            .unwrap_or_else(|| self.remaining().max(ZERO_WIDTH_ROWS)) as u64;
        if n > cap {
            return Err(DecodeError::Truncated {
                field,
                needed: usize::try_from(n.saturating_mul(min_elem as u64)).unwrap_or(usize::MAX),
                remaining: self.remaining(),
            });
        }
        Ok(n as usize)
    }
}

/// Most empty rows an array of zero-width elements may declare beyond the remaining bytes.
pub const ZERO_WIDTH_ROWS: usize = 1 << 16;

/// Appends big-endian values.
pub trait Put {
    /// Appends `self` to `w`.
    fn put(&self, w: &mut Vec<u8>);
}

macro_rules! put_be {
    ($($t:ty),*) => {$(impl Put for $t { fn put(&self, w: &mut Vec<u8>) { w.extend_from_slice(&self.to_be_bytes()); } })*};
}
put_be!(i8, u8, i16, i32, i64, f32, f64);

impl Put for bool {
    fn put(&self, w: &mut Vec<u8>) {
        w.push(u8::from(*self));
    }
}

/// Appends a string.
pub fn put_string(s: &str, field: &'static str, w: &mut Vec<u8>) -> Result<(), EncodeError> {
    if s.as_bytes().contains(&0) {
        return Err(EncodeError::NulInString { field });
    }
    ((s.len() + 1) as i32).put(w);
    w.extend_from_slice(s.as_bytes());
    w.push(0);
    Ok(())
}

/// Checks an array's length against its declared size.
pub fn check_len(field: &'static str, len: usize, expected: i64) -> Result<(), EncodeError> {
    if len as i64 == expected {
        Ok(())
    } else {
        Err(EncodeError::LengthMismatch { field, len, expected })
    }
}

/// An LCM message type.
pub trait Message: Sized {
    /// `package.name` as in the schema.
    const NAME: &'static str;
    /// The fingerprint lcm-gen computes for it (with its nested types).
    const FINGERPRINT: u64;

    /// Appends the body (no fingerprint).
    fn encode_body(&self, w: &mut Vec<u8>) -> Result<(), EncodeError>;

    /// Reads the body.
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, DecodeError>;

    /// Reads the body into `self`, keeping the buffers of its vectors and strings: the
    /// same reads, checks and result as [`Message::decode_body`]. After an error `self`
    /// holds part of the message.
    fn decode_body_into(&mut self, r: &mut Reader<'_>) -> Result<(), DecodeError> {
        *self = Self::decode_body(r)?;
        Ok(())
    }

    /// Fingerprint + body.
    fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let mut w = Vec::new();
        self.encode_into(&mut w)?;
        Ok(w)
    }

    /// Fingerprint + body into `w` (cleared first, its buffer kept).
    fn encode_into(&self, w: &mut Vec<u8>) -> Result<(), EncodeError> {
        w.clear();
        w.extend_from_slice(&Self::FINGERPRINT.to_be_bytes());
        self.encode_body(w)
    }

    /// Checks the fingerprint, reads the body, rejects trailing bytes.
    fn decode(buf: &[u8]) -> Result<Self, DecodeError> {
        let mut r = body_of::<Self>(buf)?;
        let m = Self::decode_body(&mut r)?;
        no_trailing(&r).map(|()| m)
    }

    /// [`Message::decode`] into `self`, keeping its buffers: a stream of messages whose
    /// arrays keep their lengths (a node's frames) decodes without allocating once the
    /// buffers have grown. An array of strings, arrays or structs that gets shorter drops
    /// the buffers of the elements it loses. After an error `self` holds part of the
    /// message.
    fn decode_into(&mut self, buf: &[u8]) -> Result<(), DecodeError> {
        let mut r = body_of::<Self>(buf)?;
        self.decode_body_into(&mut r)?;
        no_trailing(&r)
    }
}

/// A reader past `M`'s fingerprint, checked.
fn body_of<M: Message>(buf: &[u8]) -> Result<Reader<'_>, DecodeError> {
    let mut r = Reader::new(buf);
    let got = u64::from_be_bytes(r.array("fingerprint")?);
    if got != M::FINGERPRINT {
        return Err(DecodeError::WrongFingerprint {
            type_name: M::NAME,
            got,
            expected: M::FINGERPRINT,
        });
    }
    Ok(r)
}

/// The end of a message: no bytes may follow.
fn no_trailing(r: &Reader<'_>) -> Result<(), DecodeError> {
    match r.remaining() {
        0 => Ok(()),
        extra => Err(DecodeError::TrailingBytes { extra }),
    }
}
