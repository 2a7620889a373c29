//! The garbage fault: a Zenoh session of its own that taps the faulted topics and, on cue,
//! publishes malformed messages, well-formed ones with another token, and replays of the last
//! genuine message on one of them.

use std::path::Path;

use anyhow::{anyhow, Result};
use zenoh::handlers::RingChannel;
use zenoh::Wait;

use super::{Plan, TeleopArgs};
use crate::faults::FaultKind;
use crate::protocol::Topic;
use crate::tls::{self, TlsArgs};
use crate::transport::NetArgs;

/// A subscriber that keeps only the newest sample.
type Tap = zenoh::pubsub::Subscriber<zenoh::handlers::RingChannelHandler<zenoh::sample::Sample>>;

/// Publishes malformed messages and replays of genuine ones on a topic.
pub(super) struct Injector {
    session: zenoh::Session,
    taps: Vec<(Topic, Tap)>,
    rng: u64,
}

impl Injector {
    /// An injector for the topics of the run's garbage faults; none without such a fault.
    pub(super) fn for_faults(args: &TeleopArgs, plan: &Plan) -> Result<Option<Self>> {
        let garbage_topics: Vec<Topic> = args
            .faults
            .iter()
            .filter_map(|f| match f.kind {
                FaultKind::Garbage(t, _) => Some(t),
                _ => None,
            })
            .collect();
        if garbage_topics.is_empty() {
            return Ok(None);
        }
        Ok(Some(Injector::new(
            &plan.ports,
            crate::protocol::DEFAULT_PREFIX,
            &garbage_topics,
            plan.token,
            &args.tls,
            args.zenoh_config.as_deref(),
        )?))
    }

    fn new(
        ports: &[u16],
        prefix: &str,
        topics: &[Topic],
        seed: u64,
        tls_args: &TlsArgs,
        zenoh_config: Option<&Path>,
    ) -> Result<Self> {
        let scheme = tls::scheme(tls_args.enabled());
        let net = NetArgs {
            connect: ports
                .iter()
                .map(|p| format!("{scheme}/127.0.0.1:{p}"))
                .collect(),
            listen: vec![],
            prefix: prefix.to_string(),
            scouting: false,
            token: 0,
            zenoh_config: zenoh_config.map(Path::to_path_buf),
            tls: tls_args.clone(),
        };
        let session = net.open()?;
        let mut taps = Vec::new();
        for t in topics {
            let sub = session
                .declare_subscriber(t.key(prefix))
                .with(RingChannel::new(1))
                .wait()
                .map_err(|e| anyhow!("cannot tap {}: {e}", t.suffix()))?;
            taps.push((*t, sub));
        }
        Ok(Self {
            session,
            taps,
            rng: seed,
        })
    }

    fn next(&mut self) -> u64 {
        // xorshift64*: enough to scramble bytes.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// `count` malformed messages on `topic`, `count` well-formed ones with another token, then
    /// `count` replays of its last genuine message.
    pub(super) fn garbage(&mut self, topic: Topic, prefix: &str, count: usize) -> Result<usize> {
        let key = topic.key(prefix);
        let mut sent = 0;
        let genuine = self
            .taps
            .iter()
            .find(|(t, _)| *t == topic)
            .and_then(|(_, s)| s.try_recv().ok().flatten())
            .map(|s| s.payload().to_bytes().into_owned());
        for i in 0..count {
            let mut bytes: Vec<u8> = match (&genuine, i % 3) {
                // A genuine message with one byte changed or cut short.
                (Some(g), 0) => {
                    let mut b = g.clone();
                    let at = (self.next() as usize) % b.len();
                    b[at] ^= 0x5a;
                    b
                }
                (Some(g), 1) => g[..(self.next() as usize) % g.len()].to_vec(),
                _ => {
                    let len = (self.next() % 200) as usize;
                    (0..len).map(|_| self.next() as u8).collect()
                }
            };
            if i % 7 == 3 && bytes.len() > 4 {
                // Another protocol version.
                bytes[2] = bytes[2].wrapping_add(1);
            }
            self.session
                .put(key.as_str(), bytes)
                .wait()
                .map_err(|e| anyhow!("cannot publish garbage: {e}"))?;
            sent += 1;
        }
        if let Some(g) = &genuine {
            // Well formed, newer, but without the run's token: what a rogue peer would send.
            let mut forged = g.clone();
            forged[8..16].copy_from_slice(&(self.next() | 2).to_le_bytes());
            forged[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
            crate::codec::seal(&mut forged);
            for _ in 0..count {
                self.session
                    .put(key.as_str(), forged.clone())
                    .wait()
                    .map_err(|e| anyhow!("cannot publish a forged message: {e}"))?;
                sent += 1;
            }
        }
        if let Some(g) = genuine {
            for _ in 0..count {
                self.session
                    .put(key.as_str(), g.clone())
                    .wait()
                    .map_err(|e| anyhow!("cannot publish a duplicate: {e}"))?;
                sent += 1;
            }
        }
        Ok(sent)
    }
}
