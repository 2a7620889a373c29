//! The byte layout of the messages: little-endian, fixed-size fields, no padding.
//!
//! Written here rather than taken from a CDR crate because every message is a short header and a
//! few arrays of f64: a hand-written decoder checks each length and each value (finite, within
//! its bound) before anything is built, allocates nothing, and the layout fits in a table of
//! `docs/protocol.md`. All peers are telesync nodes, so CDR's encapsulation header and alignment
//! padding would buy nothing here.
//!
//! Header (40 bytes): `magic "TS"` · `version u16` · `kind u8` · `count u8` · `reserved u16 = 0`
//! · `token u64` · `seq u64` · `stamp_ns i64` · `time f64`. The body follows; `count` is the
//! number of joints or obstacles. The last 4 bytes are the CRC-32 (IEEE) of all the bytes before
//! them, so that a message damaged in a payload value (where any bit pattern would decode) is
//! caught. A message whose length is not exactly what its header implies, or whose CRC does not
//! match, is malformed.

use thiserror::Error;

use crate::protocol::{
    Body, Header, Joints, Message, Mode, Obstacle, Topic, MAGIC, MAX_FRAME_OBSTACLES, MAX_JOINTS,
    PROTOCOL_VERSION,
};

/// Header length (bytes).
pub const HEADER_LEN: usize = 40;

/// Length of the CRC-32 trailer (bytes).
pub const CHECKSUM_LEN: usize = 4;

/// Rewrites the CRC-32 trailer of `bytes` (a whole message) for the bytes before it.
pub fn seal(bytes: &mut [u8]) {
    if bytes.len() >= CHECKSUM_LEN {
        let end = bytes.len() - CHECKSUM_LEN;
        let crc = crc32fast::hash(&bytes[..end]);
        bytes[end..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// Why a buffer is not a message.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DecodeError {
    #[error("{given} bytes where the layout needs {required}")]
    Length { given: usize, required: usize },
    #[error("does not start with \"TS\"")]
    Magic,
    #[error("protocol version {given}, this node speaks {PROTOCOL_VERSION}")]
    Version { given: u16 },
    #[error("unknown message kind {0}")]
    Kind(u8),
    #[error("{count} entries, at most {max} allowed")]
    Count { count: usize, max: usize },
    #[error("reserved bytes are not zero")]
    Reserved,
    #[error("field {field} is not finite")]
    NonFinite { field: &'static str },
    #[error("unknown controller mode {0}")]
    Mode(u8),
    #[error("the CRC-32 does not match: the message was damaged")]
    Checksum,
}

/// Why a message was not encoded.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EncodeError {
    #[error("{field} is not finite; nothing is sent")]
    NonFinite { field: &'static str },
    #[error("{count} entries, at most {max} allowed")]
    Count { count: usize, max: usize },
}

fn finite(field: &'static str, values: &[f64]) -> Result<(), EncodeError> {
    if values.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EncodeError::NonFinite { field })
    }
}

/// Encodes `message` into `out` (cleared first). Refuses non-finite values, so that nothing
/// non-finite is ever sent.
pub fn encode(message: &Message, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    out.clear();
    let h = &message.header;
    finite("time", &[h.time])?;
    let (count, tick) = count_and_tick(&message.body)?;
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out.push(message.body.topic() as u8);
    out.push(count as u8);
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&h.token.to_le_bytes());
    out.extend_from_slice(&h.seq.to_le_bytes());
    out.extend_from_slice(&h.stamp_ns.to_le_bytes());
    out.extend_from_slice(&h.time.to_le_bytes());
    if let Some(tick) = tick {
        out.extend_from_slice(&tick.to_le_bytes());
    }
    put_body(&message.body, out)?;
    out.extend_from_slice(&crc32fast::hash(out).to_le_bytes());
    Ok(())
}

/// The header's `count` of `body` (within its bound), and its tick if it has one.
fn count_and_tick(body: &Body) -> Result<(usize, Option<u64>), EncodeError> {
    let (count, tick) = match body {
        Body::MasterJoints { q } => (q.len(), None),
        Body::Obstacles { count, .. } => (*count, None),
        Body::JointState { tick, q, v } => {
            if q.len() != v.len() {
                return Err(EncodeError::Count {
                    count: v.len(),
                    max: q.len(),
                });
            }
            (q.len(), Some(*tick))
        }
        Body::Torque { tick, tau } => (tau.len(), Some(*tick)),
        Body::Status { tick, .. } => (0, Some(*tick)),
        Body::Resume => (0, None),
    };
    let max = if body.topic() == Topic::Obstacles {
        MAX_FRAME_OBSTACLES
    } else {
        MAX_JOINTS
    };
    if count > max {
        return Err(EncodeError::Count { count, max });
    }
    Ok((count, tick))
}

/// Appends `values` to `out`, refusing a non-finite one (named `field`).
fn put(out: &mut Vec<u8>, field: &'static str, values: &[f64]) -> Result<(), EncodeError> {
    finite(field, values)?;
    for x in values {
        out.extend_from_slice(&x.to_le_bytes());
    }
    Ok(())
}

/// Appends the values of `body` after its tick.
fn put_body(body: &Body, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    match body {
        Body::MasterJoints { q } => put(out, "master q", q.as_slice())?,
        Body::Obstacles { count, obstacles } => {
            for o in &obstacles[..*count] {
                put(out, "obstacle position", &o.position)?;
                put(out, "obstacle radius", &[o.radius])?;
            }
        }
        Body::JointState { q, v, .. } => {
            put(out, "joint q", q.as_slice())?;
            put(out, "joint v", v.as_slice())?;
        }
        Body::Torque { tau, .. } => put(out, "torque", tau.as_slice())?,
        Body::Status {
            mode,
            error_norm,
            min_clearance,
            objective,
            ..
        } => {
            // The clearance is +∞ with no obstacle: sent as f64::MAX.
            let clearance = if *min_clearance == f64::INFINITY {
                f64::MAX
            } else {
                *min_clearance
            };
            put(out, "status", &[*error_norm, clearance, *objective])?;
            out.push(*mode as u8);
        }
        Body::Resume => {}
    }
    Ok(())
}

/// A cursor over the bytes, every read checked (the length is checked up front).
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut b = [0u8; N];
        b.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        b
    }

    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }

    fn f64(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        let x = f64::from_le_bytes(self.take());
        if x.is_finite() {
            Ok(x)
        } else {
            Err(DecodeError::NonFinite { field })
        }
    }

    fn joints(&mut self, count: usize, field: &'static str) -> Result<Joints, DecodeError> {
        let mut values = [0.0; MAX_JOINTS];
        for x in values.iter_mut().take(count) {
            *x = self.f64(field)?;
        }
        Ok(Joints::from_slice(&values[..count]))
    }
}

/// Body length (bytes) of a message of `topic` with `count` entries.
fn body_len(topic: Topic, count: usize) -> usize {
    match topic {
        Topic::MasterJoints => 8 * count,
        Topic::Obstacles => 32 * count,
        Topic::JointState => 8 + 16 * count,
        Topic::Torque => 8 + 8 * count,
        Topic::Status => 8 + 24 + 1,
        Topic::Resume => 0,
    }
}

/// Decodes one message; any deviation from the layout is an error, never a panic.
pub fn decode(bytes: &[u8]) -> Result<Message, DecodeError> {
    let (topic, count) = check_layout(bytes)?;
    let mut r = Reader { bytes, at: 8 };
    let header = Header {
        token: r.u64(),
        seq: r.u64(),
        stamp_ns: r.u64() as i64,
        time: r.f64("time")?,
    };
    let body = r.body(topic, count)?;
    Ok(Message { header, body })
}

/// The topic and count of a message whose header, length and CRC-32 are right.
fn check_layout(bytes: &[u8]) -> Result<(Topic, usize), DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::Length {
            given: bytes.len(),
            required: HEADER_LEN,
        });
    }
    if bytes[..2] != MAGIC {
        return Err(DecodeError::Magic);
    }
    let version = u16::from_le_bytes([bytes[2], bytes[3]]);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::Version { given: version });
    }
    let topic = Topic::from_kind(bytes[4]).ok_or(DecodeError::Kind(bytes[4]))?;
    let count = bytes[5] as usize;
    let max = match topic {
        Topic::Obstacles => MAX_FRAME_OBSTACLES,
        Topic::Status | Topic::Resume => 0,
        _ => MAX_JOINTS,
    };
    if count > max {
        return Err(DecodeError::Count { count, max });
    }
    if bytes[6] != 0 || bytes[7] != 0 {
        return Err(DecodeError::Reserved);
    }
    let required = HEADER_LEN + body_len(topic, count) + CHECKSUM_LEN;
    if bytes.len() != required {
        return Err(DecodeError::Length {
            given: bytes.len(),
            required,
        });
    }
    let (signed, trailer) = bytes.split_at(required - CHECKSUM_LEN);
    if crc32fast::hash(signed).to_le_bytes() != trailer {
        return Err(DecodeError::Checksum);
    }
    Ok((topic, count))
}

impl Reader<'_> {
    /// The body of a message of `topic` with `count` entries, after the header.
    fn body(&mut self, topic: Topic, count: usize) -> Result<Body, DecodeError> {
        Ok(match topic {
            Topic::MasterJoints => Body::MasterJoints {
                q: self.joints(count, "master q")?,
            },
            Topic::Obstacles => {
                let mut obstacles = [Obstacle::default(); MAX_FRAME_OBSTACLES];
                for o in obstacles.iter_mut().take(count) {
                    for p in o.position.iter_mut() {
                        *p = self.f64("obstacle position")?;
                    }
                    o.radius = self.f64("obstacle radius")?;
                }
                Body::Obstacles { count, obstacles }
            }
            Topic::JointState => {
                let tick = self.u64();
                let q = self.joints(count, "joint q")?;
                let v = self.joints(count, "joint v")?;
                Body::JointState { tick, q, v }
            }
            Topic::Torque => {
                let tick = self.u64();
                Body::Torque {
                    tick,
                    tau: self.joints(count, "torque")?,
                }
            }
            Topic::Status => self.status()?,
            Topic::Resume => Body::Resume,
        })
    }

    fn status(&mut self) -> Result<Body, DecodeError> {
        let tick = self.u64();
        let error_norm = self.f64("error norm")?;
        let clearance = self.f64("clearance")?;
        let objective = self.f64("objective")?;
        let byte = self.take::<1>()[0];
        Ok(Body::Status {
            tick,
            mode: Mode::from_byte(byte).ok_or(DecodeError::Mode(byte))?,
            error_norm,
            min_clearance: if clearance == f64::MAX {
                f64::INFINITY
            } else {
                clearance
            },
            objective,
        })
    }
}
