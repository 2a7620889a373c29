//! The wire format's cost per message: encoding a joint state, decoding it through the inbox's
//! checks. The real-time loop's timing (jitter, state → torque latency) is measured by
//! `telesync-net teleop`, which writes it to timing.json.

use telesync_net::codec::{decode, encode};
use telesync_net::inbox::Inbox;
use telesync_net::protocol::{Body, Header, Joints, Message, Topic};

fn main() {
    divan::main();
}

fn joint_state(seq: u64) -> Message {
    Message {
        header: Header {
            token: 7,
            seq,
            stamp_ns: 1_765_000_000_000_000_000,
            time: 1.234,
        },
        body: Body::JointState {
            tick: seq,
            q: Joints::from_slice(&[0.1, 0.2, 0.3]),
            v: Joints::from_slice(&[0.0, -0.1, 0.05]),
        },
    }
}

#[divan::bench]
fn encode_joint_state(bencher: divan::Bencher) {
    let m = joint_state(1);
    let mut buf = Vec::with_capacity(256);
    bencher.bench_local(|| {
        encode(divan::black_box(&m), &mut buf).unwrap();
        buf.len()
    });
}

#[divan::bench]
fn decode_joint_state(bencher: divan::Bencher) {
    let mut buf = Vec::new();
    encode(&joint_state(1), &mut buf).unwrap();
    bencher.bench_local(|| decode(divan::black_box(&buf)).unwrap());
}

#[divan::bench]
fn inbox_accepts_in_order(bencher: divan::Bencher) {
    let mut inbox = Inbox::new(Topic::JointState, 7);
    let mut seq = 0;
    let mut buf = Vec::new();
    bencher.bench_local(|| {
        seq += 1;
        encode(&joint_state(seq), &mut buf).unwrap();
        inbox.accept(&buf).is_some()
    });
}
