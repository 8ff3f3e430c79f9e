//! YARP Bottles in their binary form, for both generations in the field.
//!
//! A Bottle is a list of values, each written as an int32 type tag and its payload, all
//! little-endian (YARP `doc/005_first_steps/data_rep.dox`). A list whose elements all have
//! the same scalar type is "specialised": its tag is `LIST + element tag` and the elements
//! are written without their own tags (a `yarp::sig::Vector` of doubles is exactly such a
//! list). The tags changed between YARP 3.x and 4.x, so every encode and decode takes the
//! [`Generation`]:
//!
//! | type    | 3.x (`yarp/os/Bottle.h`) | 4.x (observed against YARP 4.0, issue 5) |
//! |---------|--------------------------|------------------------------------------|
//! | INT32   | 1                        | 1                                        |
//! | INT64   | 17                       | 17                                       |
//! | VOCAB32 | 9                        | 9                                        |
//! | VOCAB64 | -                        | 18                                       |
//! | FLOAT32 | 128                      | 10                                       |
//! | FLOAT64 | 10                       | 20                                       |
//! | STRING  | 4 (no NUL, see below)    | 4 (no NUL)                               |
//! | BLOB    | 12                       | 12                                       |
//! | LIST    | 256                      | 256                                      |
//!
//! Strings: the length counts the bytes, with no NUL, in both generations (YARP since 2015,
//! `StoreString::writeRaw` in `src/libYARP_os/src/yarp/os/impl/BottleImpl.cpp`; seen on
//! 3.12.3: `04 00 00 00 06 00 00 00 6a 6f 69 6e 74 30` for `"joint0"`, issue 12).
//! `data_rep.dox`'s examples are older and count a NUL: such a trailing NUL is dropped
//! when read. Return values of 4.x thrift methods are VOCAB32 (tag 9), not VOCAB64.
//!
//! INT8 (32) and INT16 (64) are decoded too. The decoder never panics and never allocates
//! more than the input could hold: it is fed whatever a peer on the network sends.

use std::fmt;

/// Which YARP wire generation a peer speaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Generation {
    /// YARP 3.x: FLOAT64 = 10, the classic vocab RPC.
    V3,
    /// YARP 4.x: FLOAT64 = 20, VOCAB64 = 18, thrift RPC.
    V4,
}

/// INT8 (`yarp/os/Bottle.h`, both generations).
pub const TAG_INT8: i32 = 32;
/// INT16.
pub const TAG_INT16: i32 = 64;
/// INT32.
pub const TAG_INT32: i32 = 1;
/// INT64.
pub const TAG_INT64: i32 = 1 + 16;
/// VOCAB32 (a 4-character vocab).
pub const TAG_VOCAB32: i32 = 1 + 8;
/// STRING (length-prefixed, NUL-terminated).
pub const TAG_STRING: i32 = 4;
/// BLOB (length-prefixed bytes).
pub const TAG_BLOB: i32 = 4 + 8;
/// LIST (or'ed with the element tag for a homogeneous list).
pub const TAG_LIST: i32 = 256;
/// 3.x FLOAT64 (`yarp/os/Bottle.h`: `2 + 8`).
pub const TAG_V3_FLOAT64: i32 = 2 + 8;
/// 3.x FLOAT32 (`yarp/os/Bottle.h`: `128`).
pub const TAG_V3_FLOAT32: i32 = 128;
/// 4.x FLOAT64 (observed: a `Vector<double>` header is 0x114 on 4.0).
pub const TAG_V4_FLOAT64: i32 = 20;
/// 4.x FLOAT32 (observed).
pub const TAG_V4_FLOAT32: i32 = 10;
/// 4.x VOCAB64 (observed).
pub const TAG_V4_VOCAB64: i32 = 18;

/// Deepest list nesting the decoder accepts (YARP messages here nest 4 deep at most).
pub const MAX_DEPTH: usize = 16;

/// One value of a Bottle.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// INT32 (INT8 and INT16 are widened to it when decoded).
    Int32(i32),
    /// INT64.
    Int64(i64),
    /// FLOAT64 (FLOAT32 is widened to it when decoded).
    Float64(f64),
    /// A vocab of up to 4 characters, first character in the lowest byte.
    Vocab32(u32),
    /// A 4.x vocab of up to 8 characters.
    Vocab64(u64),
    /// A string (its NUL is not kept).
    String(String),
    /// Raw bytes.
    Blob(Vec<u8>),
    /// A nested list.
    List(Vec<Value>),
}

/// A malformed Bottle. Always the peer's fault (or a wrong [`Generation`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The bytes ended inside a value.
    #[error("bottle truncated at byte {0}")]
    Truncated(usize),
    /// A type tag this generation does not define.
    #[error("unknown bottle tag {tag} at byte {at}")]
    UnknownTag {
        /// The tag read.
        tag: i32,
        /// Where (byte offset).
        at: usize,
    },
    /// A negative length or count, or one larger than the bytes left.
    #[error("impossible length {len} at byte {at}")]
    BadLength {
        /// The length read.
        len: i64,
        /// Where (byte offset).
        at: usize,
    },
    /// Lists nested deeper than [`MAX_DEPTH`].
    #[error("bottle nested too deep")]
    TooDeep,
    /// Bytes left over after the top-level list.
    #[error("{0} trailing bytes after the bottle")]
    Trailing(usize),
}

impl DecodeError {
    /// Whether more bytes could complete the bottle (it is cut short, not malformed).
    /// RPC replies carry no length, so their reader decodes until this is false.
    pub fn needs_more(&self) -> bool {
        match self {
            DecodeError::Truncated(_) => true,
            DecodeError::BadLength { len, .. } => *len >= 0,
            _ => false,
        }
    }
}

/// Builds a vocab from up to 4 ASCII characters (`yarp::os::createVocab32`).
pub const fn vocab(s: &str) -> u32 {
    let b = s.as_bytes();
    let mut v = 0u32;
    let mut i = 0;
    while i < b.len() && i < 4 {
        v |= (b[i] as u32) << (8 * i);
        i += 1;
    }
    v
}

/// The characters of a vocab (lowest byte first, stopping at the first zero byte).
pub fn vocab_text(v: u64) -> String {
    v.to_le_bytes()
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| if c.is_ascii_graphic() { c as char } else { '?' })
        .collect()
}

impl Value {
    /// The 4-character vocab `s` (`[ok]`, `[get]`, ...).
    pub fn vocab(s: &str) -> Value {
        Value::Vocab32(vocab(s))
    }

    /// The vocab's characters, for either vocab width.
    pub fn as_vocab(&self) -> Option<String> {
        match *self {
            Value::Vocab32(v) => Some(vocab_text(u64::from(v))),
            Value::Vocab64(v) => Some(vocab_text(v)),
            _ => None,
        }
    }

    /// Whether this is the vocab `s`, whatever its width.
    pub fn is_vocab(&self, s: &str) -> bool {
        self.as_vocab().is_some_and(|v| v == s)
    }

    /// An integer of either width.
    pub fn as_int(&self) -> Option<i64> {
        match *self {
            Value::Int32(i) => Some(i64::from(i)),
            Value::Int64(i) => Some(i),
            _ => None,
        }
    }

    /// A number, integer or float, as f64.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Float64(f) => Some(f),
            Value::Int32(i) => Some(f64::from(i)),
            Value::Int64(i) => Some(i as f64),
            _ => None,
        }
    }

    /// A list's items.
    pub fn as_list(&self) -> Option<&[Value]> {
        match self {
            Value::List(l) => Some(l),
            _ => None,
        }
    }

    /// A string's text.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// The tag this value is written with in `gen`.
    fn tag(&self, generation: Generation) -> i32 {
        match (self, generation) {
            (Value::Int32(_), _) => TAG_INT32,
            (Value::Int64(_), _) => TAG_INT64,
            (Value::Float64(_), Generation::V3) => TAG_V3_FLOAT64,
            (Value::Float64(_), Generation::V4) => TAG_V4_FLOAT64,
            (Value::Vocab32(_), _) => TAG_VOCAB32,
            // 3.x has no 64-bit vocab: written as the 32-bit one (truncated to 4 chars).
            (Value::Vocab64(_), Generation::V3) => TAG_VOCAB32,
            (Value::Vocab64(_), Generation::V4) => TAG_V4_VOCAB64,
            (Value::String(_), _) => TAG_STRING,
            (Value::Blob(_), _) => TAG_BLOB,
            (Value::List(_), _) => TAG_LIST,
        }
    }
}

impl fmt::Display for Value {
    /// YARP's text form (`[ok]`, `(1 2.0 "s")`), for messages and logs only.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Int32(i) => write!(f, "{i}"),
            Value::Int64(i) => write!(f, "{i}"),
            Value::Float64(x) => write!(f, "{x:?}"),
            Value::Vocab32(_) | Value::Vocab64(_) => {
                write!(f, "[{}]", self.as_vocab().unwrap_or_default())
            }
            Value::String(s) => write!(f, "{s:?}"),
            Value::Blob(b) => write!(f, "{{{} bytes}}", b.len()),
            Value::List(items) => {
                f.write_str("(")?;
                for (i, v) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(" ")?;
                    }
                    write!(f, "{v}")?;
                }
                f.write_str(")")
            }
        }
    }
}

/// How lists are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ListStyle {
    /// As `yarp::os::Bottle` writes them: a list whose elements all share one scalar type is
    /// specialised (`LIST + tag`, untagged elements). A `Vector<double>` is written so.
    Bottle,
    /// As YARP's thrift `WireWriter` writes them: the call (or reply) itself and every
    /// struct a mixed list (`LIST`, every element tagged, `writeListHeader`); a thrift
    /// `list<i32>` or `list<double>` (and a `yarp::sig::Vector`) specialised: `LIST + INT32`
    /// or `LIST + FLOAT64`, the count, then the raw values (`writeListBegin(tag, n)` and
    /// `writeBlock`, the generated `ControlBoardMsgs.cpp` of YARP 4.0.0). YARP 4's reader
    /// refuses a mixed list where it expects a `list<i32>` (`_etype.code !=
    /// expected_tag`), so the form matters. Here a nested, non-empty list whose elements
    /// are all [`Value::Int32`] or all [`Value::Float64`] is such a list: no struct this
    /// crate writes or answers has only `i32` or only `double` fields. Thrift RPC calls
    /// are written so.
    Wire,
}

/// Encodes a top-level Bottle (a list) for `generation`.
pub fn encode(items: &[Value], generation: Generation, style: ListStyle) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    encode_list(items, generation, style, true, &mut out);
    out
}

/// The element tag a list is specialised on, if it is (see [`ListStyle`]).
fn shared_tag(items: &[Value], generation: Generation, style: ListStyle, top: bool) -> Option<i32> {
    let first = items.first()?.tag(generation);
    if first == TAG_LIST || items.iter().any(|v| v.tag(generation) != first) {
        return None;
    }
    match style {
        ListStyle::Bottle => Some(first),
        // A thrift `list<i32>` / `list<double>`; the call itself is never one.
        ListStyle::Wire => {
            let numbers = matches!(items[0], Value::Int32(_) | Value::Float64(_));
            (!top && numbers).then_some(first)
        }
    }
}

fn put_i32(out: &mut Vec<u8>, v: i32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn encode_list(
    items: &[Value],
    generation: Generation,
    style: ListStyle,
    top: bool,
    out: &mut Vec<u8>,
) {
    let shared = shared_tag(items, generation, style, top);
    put_i32(out, TAG_LIST | shared.unwrap_or(0));
    put_i32(out, items.len() as i32);
    for v in items {
        // A nested list's own tag (written by `encode_list`) doubles as its type tag.
        if shared.is_none() && !matches!(v, Value::List(_)) {
            put_i32(out, v.tag(generation));
        }
        encode_payload(v, generation, style, out);
    }
}

fn encode_payload(v: &Value, generation: Generation, style: ListStyle, out: &mut Vec<u8>) {
    match v {
        Value::Int32(i) => put_i32(out, *i),
        Value::Int64(i) => out.extend_from_slice(&i.to_le_bytes()),
        Value::Float64(x) => out.extend_from_slice(&x.to_le_bytes()),
        Value::Vocab32(x) => out.extend_from_slice(&x.to_le_bytes()),
        Value::Vocab64(x) => match generation {
            Generation::V3 => out.extend_from_slice(&(*x as u32).to_le_bytes()),
            Generation::V4 => out.extend_from_slice(&x.to_le_bytes()),
        },
        Value::String(s) => {
            put_i32(out, s.len() as i32);
            out.extend_from_slice(s.as_bytes());
        }
        Value::Blob(b) => {
            put_i32(out, b.len() as i32);
            out.extend_from_slice(b);
        }
        Value::List(items) => encode_list(items, generation, style, false, out),
    }
}

/// Decodes a top-level Bottle, refusing trailing bytes.
pub fn decode(bytes: &[u8], generation: Generation) -> Result<Vec<Value>, DecodeError> {
    let mut r = Reader {
        bytes,
        at: 0,
        generation,
    };
    let (items, used) = decode_prefix_inner(&mut r)?;
    if used != bytes.len() {
        return Err(DecodeError::Trailing(bytes.len() - used));
    }
    Ok(items)
}

/// Decodes one Bottle from the start of `bytes`; returns it and the bytes it used. RPC
/// replies come without a length, so the Bottle's own structure says where it ends.
pub fn decode_prefix(
    bytes: &[u8],
    generation: Generation,
) -> Result<(Vec<Value>, usize), DecodeError> {
    let mut r = Reader {
        bytes,
        at: 0,
        generation,
    };
    decode_prefix_inner(&mut r)
}

fn decode_prefix_inner(r: &mut Reader<'_>) -> Result<(Vec<Value>, usize), DecodeError> {
    let at = r.at;
    let tag = r.i32()?;
    if tag & TAG_LIST == 0 {
        return Err(DecodeError::UnknownTag { tag, at });
    }
    match r.value(tag, 0)? {
        Value::List(items) => Ok((items, r.at)),
        _ => Err(DecodeError::UnknownTag { tag, at }),
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    generation: Generation,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], DecodeError> {
        let end = self
            .at
            .checked_add(n)
            .ok_or(DecodeError::Truncated(self.at))?;
        let s = self
            .bytes
            .get(self.at..end)
            .ok_or(DecodeError::Truncated(self.bytes.len()))?;
        self.at = end;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let s = self.take(N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    fn i32(&mut self) -> Result<i32, DecodeError> {
        Ok(i32::from_le_bytes(self.array()?))
    }

    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// A length or count: not negative, and no larger than the bytes left (every element
    /// takes at least one byte), so a hostile count cannot make us allocate.
    fn length(&mut self) -> Result<usize, DecodeError> {
        let at = self.at;
        let len = self.i32()?;
        if len < 0 || len as usize > self.remaining() {
            return Err(DecodeError::BadLength {
                len: i64::from(len),
                at,
            });
        }
        Ok(len as usize)
    }

    fn list(&mut self, tag: i32, depth: usize) -> Result<Value, DecodeError> {
        if depth >= MAX_DEPTH {
            return Err(DecodeError::TooDeep);
        }
        let count = self.length()?;
        let shared = tag & !TAG_LIST;
        let mut items = Vec::with_capacity(count.min(1024));
        for _ in 0..count {
            let item_tag = if shared != 0 { shared } else { self.i32()? };
            items.push(self.value(item_tag, depth + 1)?);
        }
        Ok(Value::List(items))
    }

    fn value(&mut self, tag: i32, depth: usize) -> Result<Value, DecodeError> {
        let at = self.at;
        let g = self.generation;
        Ok(match tag {
            TAG_INT32 => Value::Int32(self.i32()?),
            TAG_INT8 => Value::Int32(i32::from(i8::from_le_bytes(self.array()?))),
            TAG_INT16 => Value::Int32(i32::from(i16::from_le_bytes(self.array()?))),
            TAG_INT64 => Value::Int64(i64::from_le_bytes(self.array()?)),
            TAG_VOCAB32 => Value::Vocab32(u32::from_le_bytes(self.array()?)),
            TAG_V4_VOCAB64 if g == Generation::V4 => {
                Value::Vocab64(u64::from_le_bytes(self.array()?))
            }
            TAG_V3_FLOAT64 if g == Generation::V3 => {
                Value::Float64(f64::from_le_bytes(self.array()?))
            }
            TAG_V4_FLOAT64 if g == Generation::V4 => {
                Value::Float64(f64::from_le_bytes(self.array()?))
            }
            TAG_V3_FLOAT32 if g == Generation::V3 => {
                Value::Float64(f64::from(f32::from_le_bytes(self.array()?)))
            }
            TAG_V4_FLOAT32 if g == Generation::V4 => {
                Value::Float64(f64::from(f32::from_le_bytes(self.array()?)))
            }
            TAG_STRING => {
                let len = self.length()?;
                let mut s = self.take(len)?;
                // YARP before 2015 (data_rep.dox) counted a NUL in the length; 3.x and
                // 4.x do not. A trailing NUL is dropped (`StoreString::readRaw` does too).
                if let [head @ .., 0] = s {
                    s = head;
                }
                Value::String(String::from_utf8_lossy(s).into_owned())
            }
            TAG_BLOB => {
                let len = self.length()?;
                Value::Blob(self.take(len)?.to_vec())
            }
            t if t & TAG_LIST != 0 && t & !(TAG_LIST | 0xff) == 0 => {
                // A nested list: mixed (256) or specialised (256 + scalar tag).
                let shared = t & !TAG_LIST;
                if shared != 0 && !self.is_scalar_tag(shared) {
                    return Err(DecodeError::UnknownTag { tag, at });
                }
                self.list(t, depth)?
            }
            _ => return Err(DecodeError::UnknownTag { tag, at }),
        })
    }

    fn is_scalar_tag(&self, tag: i32) -> bool {
        let common = [
            TAG_INT8,
            TAG_INT16,
            TAG_INT32,
            TAG_INT64,
            TAG_VOCAB32,
            TAG_STRING,
            TAG_BLOB,
        ];
        common.contains(&tag)
            || match self.generation {
                Generation::V3 => tag == TAG_V3_FLOAT64 || tag == TAG_V3_FLOAT32,
                Generation::V4 => {
                    tag == TAG_V4_FLOAT64 || tag == TAG_V4_FLOAT32 || tag == TAG_V4_VOCAB64
                }
            }
    }
}

/// Formats a Bottle in YARP's text form, for error messages.
pub fn to_text(items: &[Value]) -> String {
    let s = Value::List(items.to_vec()).to_string();
    s[1..s.len() - 1].to_string()
}

#[cfg(test)]
mod tests;
