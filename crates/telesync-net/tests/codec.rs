//! The wire format: every message survives a round trip; anything else is refused and counted,
//! never a panic.

use telesync_core::rng::SplitMix64;
use telesync_net::codec::{
    decode, encode, seal, DecodeError, EncodeError, CHECKSUM_LEN, HEADER_LEN,
};
use telesync_net::inbox::Inbox;
use telesync_net::protocol::{
    Body, Header, Joints, Message, Mode, Obstacle, Topic, MAX_JOINTS, PROTOCOL_VERSION,
};

const TOKEN: u64 = 0xfeed_beef;

fn header(seq: u64) -> Header {
    Header {
        token: TOKEN,
        seq,
        stamp_ns: 1_765_000_000_123_456_789,
        time: 12.346,
    }
}

fn samples() -> Vec<Message> {
    let q = Joints::from_slice(&[0.1, -1.2, 2.5]);
    let bodies = vec![
        Body::MasterJoints { q },
        Body::obstacles(&[
            Obstacle {
                position: [0.03, -0.28, 0.0],
                radius: 0.02,
            },
            Obstacle {
                position: [-0.3, 0.1, 0.05],
                radius: 0.01,
            },
        ]),
        Body::obstacles(&[]),
        Body::JointState {
            tick: 6173,
            q,
            v: Joints::from_slice(&[0.0, 1e-3, -4.0]),
        },
        Body::Torque {
            tick: 6173,
            tau: Joints::from_slice(&[1.5, -0.25, 0.0]),
        },
        Body::Status {
            tick: 6173,
            mode: Mode::Joining,
            error_norm: 1.2e-3,
            min_clearance: f64::INFINITY,
            objective: 0.7,
        },
        Body::Resume,
    ];
    bodies
        .into_iter()
        .enumerate()
        .map(|(i, body)| Message {
            header: header(i as u64 + 1),
            body,
        })
        .collect()
}

#[test]
fn every_message_comes_back_as_it_was_sent() {
    let mut buf = Vec::new();
    for m in samples() {
        encode(&m, &mut buf).unwrap();
        assert_eq!(decode(&buf).unwrap(), m, "{:?}", m.body.topic());
    }
}

#[test]
fn a_joint_state_of_three_joints_is_100_bytes() {
    let mut buf = Vec::new();
    encode(&samples()[3], &mut buf).unwrap();
    assert_eq!(buf.len(), HEADER_LEN + 8 + 2 * 3 * 8 + CHECKSUM_LEN);
    assert_eq!(buf.len(), 100);
    assert_eq!(&buf[..2], b"TS");
    assert_eq!(u16::from_le_bytes([buf[2], buf[3]]), PROTOCOL_VERSION);
    assert_eq!(buf[4], Topic::JointState as u8);
    assert_eq!(u64::from_le_bytes(buf[16..24].try_into().unwrap()), 4);
}

#[test]
fn nothing_non_finite_is_encoded() {
    let mut buf = Vec::new();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let m = Message {
            header: header(1),
            body: Body::Torque {
                tick: 1,
                tau: Joints::from_slice(&[0.0, bad, 1.0]),
            },
        };
        assert_eq!(
            encode(&m, &mut buf),
            Err(EncodeError::NonFinite { field: "torque" })
        );
    }
}

#[test]
fn a_non_finite_value_on_the_wire_is_refused() {
    let mut buf = Vec::new();
    encode(&samples()[4], &mut buf).unwrap();
    let at = HEADER_LEN + 8 + 8;
    buf[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(decode(&buf), Err(DecodeError::Checksum));
    // Even with a CRC that matches (a sender that computed it over the NaN).
    seal(&mut buf);
    assert_eq!(
        decode(&buf),
        Err(DecodeError::NonFinite { field: "torque" })
    );
}

#[test]
fn a_value_damaged_on_the_way_is_caught_by_the_crc() {
    let mut buf = Vec::new();
    encode(&samples()[4], &mut buf).unwrap();
    // One bit of a torque: still a finite number, so only the CRC can tell.
    let at = HEADER_LEN + 8 + 3;
    buf[at] ^= 0x01;
    assert_eq!(decode(&buf), Err(DecodeError::Checksum));
}

#[test]
fn another_version_is_named_as_such() {
    let mut buf = Vec::new();
    encode(&samples()[0], &mut buf).unwrap();
    buf[2..4].copy_from_slice(&(PROTOCOL_VERSION + 1).to_le_bytes());
    assert_eq!(
        decode(&buf),
        Err(DecodeError::Version {
            given: PROTOCOL_VERSION + 1
        })
    );
}

#[test]
fn too_many_joints_are_refused_before_reading_them() {
    let mut buf = Vec::new();
    encode(&samples()[0], &mut buf).unwrap();
    buf[5] = (MAX_JOINTS + 1) as u8;
    assert!(matches!(decode(&buf), Err(DecodeError::Count { .. })));
}

/// Random bytes, and valid messages with random bytes changed, cut or appended: decode returns
/// a value or an error, never panics; whatever decodes encodes back to the same bytes. Changed
/// bytes are caught by the CRC; half of them get a matching CRC (`seal`), so that the fuzzer
/// also reaches the bodies' checks.
#[test]
fn the_decoder_survives_random_and_mutated_bytes() {
    let mut rng = SplitMix64::new(7);
    let mut valid = Vec::new();
    for m in samples() {
        let mut b = Vec::new();
        encode(&m, &mut b).unwrap();
        valid.push(b);
    }
    let mut accepted = 0;
    let mut damaged_accepted = 0;
    let mut again = Vec::new();
    for i in 0..200_000 {
        let bytes: Vec<u8> = if i % 2 == 0 {
            let len = (rng.next_u64() % 300) as usize;
            (0..len).map(|_| rng.next_u64() as u8).collect()
        } else {
            let original = &valid[(rng.next_u64() as usize) % valid.len()];
            let mut b = original.clone();
            match rng.next_u64() % 3 {
                0 => {
                    for _ in 0..1 + rng.next_u64() % 3 {
                        let at = (rng.next_u64() as usize) % b.len();
                        b[at] = rng.next_u64() as u8;
                    }
                    if rng.next_u64().is_multiple_of(2) {
                        seal(&mut b);
                    } else if b != *original && decode(&b).is_ok() {
                        damaged_accepted += 1;
                    }
                }
                1 => b.truncate((rng.next_u64() as usize) % b.len()),
                _ => b.push(rng.next_u64() as u8),
            }
            b
        };
        if let Ok(m) = decode(&bytes) {
            accepted += 1;
            encode(&m, &mut again).unwrap();
            // A status's +∞ clearance travels as f64::MAX; everything else is bit-exact.
            if m.body.topic() != Topic::Status {
                assert_eq!(again, bytes);
            }
        }
    }
    // Without a matching CRC no damaged message decodes.
    assert_eq!(damaged_accepted, 0);
    // Sealed single-byte changes in payload values decode: the fuzzer reached the bodies.
    assert!(accepted > 1000, "only {accepted} decoded");
}

fn bytes_of(m: &Message) -> Vec<u8> {
    let mut b = Vec::new();
    encode(m, &mut b).unwrap();
    b
}

#[test]
fn duplicated_out_of_order_and_foreign_messages_are_counted_and_dropped() {
    let mut inbox = Inbox::new(Topic::Torque, TOKEN);
    let torque = |seq: u64, token: u64| Message {
        header: Header {
            token,
            ..header(seq)
        },
        body: Body::Torque {
            tick: seq,
            tau: Joints::from_slice(&[1.0, 2.0, 3.0]),
        },
    };
    assert!(inbox.accept(&bytes_of(&torque(1, TOKEN))).is_some());
    assert!(inbox.accept(&bytes_of(&torque(3, TOKEN))).is_some());
    assert!(inbox.accept(&bytes_of(&torque(3, TOKEN))).is_none());
    assert!(inbox.accept(&bytes_of(&torque(2, TOKEN))).is_none());
    assert!(inbox.accept(&bytes_of(&torque(4, TOKEN ^ 1))).is_none());
    assert!(inbox.accept(&bytes_of(&samples()[0])).is_none());
    assert!(inbox.accept(&[1, 2, 3]).is_none());
    let mut other = bytes_of(&torque(5, TOKEN));
    other[2] = 9;
    assert!(inbox.accept(&other).is_none());
    assert!(inbox.accept(&bytes_of(&torque(5, TOKEN))).is_some());
    let c = inbox.counts;
    assert_eq!(
        (
            c.accepted,
            c.duplicated,
            c.out_of_order,
            c.foreign,
            c.wrong_topic,
            c.malformed,
            c.wrong_version
        ),
        (3, 1, 1, 1, 1, 1, 1)
    );
}
