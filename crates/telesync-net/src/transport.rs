//! Zenoh sessions, publishers and subscribers for the nodes.
//!
//! Defaults are loopback only: a node listens on `tcp/127.0.0.1:0` unless told otherwise,
//! connects only to the endpoints it is given, and has Zenoh's multicast and gossip scouting off
//! (multicast scouting sends to a multicast group; gossip passes locators on to peers). On a LAN
//! `--scouting` turns both on. Zenoh's TCP and TLS transports are compiled in; with
//! `--tls-cert/--tls-key/--tls-ca` a node speaks only TLS with mutual authentication (see
//! [`crate::tls`]) and listens on `tls/127.0.0.1:0` by default. `--zenoh-config` starts from a
//! Zenoh configuration file.
//!
//! Unless `ZENOH_RUNTIME` says otherwise, Zenoh receives on one thread instead of two
//! ([`tune_zenoh_runtime`]). Zenoh's low-latency transport (`transport/unicast/lowlatency`,
//! through `--zenoh-config`) is faster on loopback but not the default: it writes from the
//! publishing thread and ignores congestion control, so a peer that stops reading (a stopped
//! process, a congested link) would, once the socket's buffers are full, block the robot's or
//! the controller's loop instead of dropping its messages. Measured on loopback at 500 Hz:
//! [docs/online.md](../../../docs/online.md#timing), Timing.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use clap::Args;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;
use zenoh::{Config, Session, Wait};

use crate::arrivals::{arrivals, Arrival, Arrivals};
use crate::clock::unix_ns;
use crate::codec::encode;
use crate::inbox::Inbox;
use crate::protocol::{Body, Header, Message, Topic, DEFAULT_PREFIX};
use crate::tls::{self, TlsArgs};

/// How a node reaches its peers.
#[derive(Debug, Clone, Args)]
pub struct NetArgs {
    /// Endpoint to connect to (e.g. tcp/127.0.0.1:7447); repeatable.
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint to listen on; repeatable. Default: tcp/127.0.0.1:0 (loopback, any free port),
    /// tls/127.0.0.1:0 with TLS on.
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Key prefix of every topic.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// Turn on Zenoh's multicast and gossip scouting (LAN discovery; off by default).
    #[arg(long)]
    pub scouting: bool,
    /// The run's session token (hex); messages without it are dropped.
    #[arg(long, value_parser = parse_token, default_value = "0")]
    pub token: u64,
    /// A Zenoh configuration file (JSON5) to start from; the flags above override it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    #[command(flatten)]
    pub tls: TlsArgs,
}

/// A token from hexadecimal.
pub fn parse_token(s: &str) -> Result<u64, String> {
    u64::from_str_radix(s.trim_start_matches("0x"), 16)
        .map_err(|e| format!("{s:?}: expected a hexadecimal token of at most 16 digits ({e})"))
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).unwrap_or_else(|_| "[]".to_string())
}

impl NetArgs {
    /// The endpoints the node listens on: `--listen`, or loopback on any free port.
    pub fn listen_endpoints(&self) -> Vec<String> {
        if self.listen.is_empty() {
            vec![format!("{}/127.0.0.1:0", tls::scheme(self.tls.enabled()))]
        } else {
            self.listen.clone()
        }
    }

    /// The Zenoh configuration these flags describe.
    pub fn config(&self) -> Result<Config> {
        let mut c = match &self.zenoh_config {
            Some(p) => Config::from_file(p)
                .map_err(|e| anyhow!("cannot read the Zenoh config {}: {e}", p.display()))?,
            None => Config::default(),
        };
        let listen = self.listen_endpoints();
        let endpoints: Vec<String> = listen.iter().chain(&self.connect).cloned().collect();
        self.tls.apply(&mut c, &endpoints)?;
        let scouting = if self.scouting { "true" } else { "false" };
        let mut set = |key: &str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| anyhow!("Zenoh config {key} = {value}: {e}"))
        };
        set("mode", "\"peer\"".into())?;
        set("listen/endpoints", json_list(&listen))?;
        set("connect/endpoints", json_list(&self.connect))?;
        set("scouting/multicast/enabled", scouting.into())?;
        set("scouting/gossip/enabled", scouting.into())?;
        // Peers started a moment apart find each other within a tenth of a second.
        set(
            "connect/retry",
            "{period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2}".into(),
        )?;
        Ok(c)
    }

    /// Opens the session.
    pub fn open(&self) -> Result<Session> {
        let config = self.config()?;
        zenoh::open(config)
            .wait()
            .map_err(|e| anyhow!("cannot open the Zenoh session: {e}"))
    }
}

/// Zenoh's runtime for a node, set before its first session: one receiving thread (Zenoh's
/// default is two, which hand each message over between them), unless `ZENOH_RUNTIME` is
/// already set. Call it before any other thread starts (it sets the environment variable).
pub fn tune_zenoh_runtime() {
    if std::env::var_os(ZENOH_RUNTIME).is_none() {
        std::env::set_var(ZENOH_RUNTIME, "(rx: (worker_threads: 1))");
    }
}

/// The environment variable Zenoh reads its runtime's thread counts from.
pub const ZENOH_RUNTIME: &str = "ZENOH_RUNTIME";

/// The sending end of one topic: numbers, stamps and encodes each message.
pub struct Outbox {
    publisher: Publisher<'static>,
    topic: Topic,
    token: u64,
    seq: u64,
    buffer: Vec<u8>,
    /// The time-stamp of the last message sent (UNIX ns; 0 before the first).
    pub stamp_ns: i64,
    /// Scenario-time windows (start, end) in which nothing is sent (the `drop` fault).
    pub mute: Vec<(f64, f64)>,
}

impl Outbox {
    /// A publisher of `topic` under `prefix`, for real-time traffic: highest priority, not
    /// batched, dropped rather than blocking when the link is congested.
    pub fn new(session: &Session, prefix: &str, topic: Topic, token: u64) -> Result<Self> {
        let publisher = session
            .declare_publisher(topic.key(prefix))
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::RealTime)
            .express(true)
            .wait()
            .map_err(|e| anyhow!("cannot declare the publisher of {}: {e}", topic.suffix()))?;
        Ok(Self {
            publisher,
            topic,
            token,
            seq: 0,
            buffer: Vec::with_capacity(1024),
            stamp_ns: 0,
            mute: Vec::new(),
        })
    }

    /// Sends `body` with the sample time `time` (s); returns whether it went out (false inside a
    /// mute window).
    pub fn send(&mut self, time: f64, body: Body) -> Result<bool> {
        debug_assert_eq!(body.topic(), self.topic);
        self.seq += 1;
        self.stamp_ns = unix_ns();
        let message = Message {
            header: Header {
                token: self.token,
                seq: self.seq,
                stamp_ns: self.stamp_ns,
                time,
            },
            body,
        };
        encode(&message, &mut self.buffer)
            .with_context(|| format!("cannot encode a {} message", self.topic.suffix()))?;
        if self.mute.iter().any(|(a, b)| time >= *a && time < *b) {
            return Ok(false);
        }
        self.publisher
            .put(self.buffer.as_slice())
            .wait()
            .map_err(|e| anyhow!("cannot publish on {}: {e}", self.topic.suffix()))?;
        Ok(true)
    }
}

/// The receiving end of one topic: a ring of the newest samples, each stamped on arrival by
/// Zenoh's callback (see [`crate::arrivals`]), and the [`Inbox`] checks.
pub struct Receiver {
    _subscriber: Subscriber<()>,
    ring: Arrivals<Sample>,
    pub inbox: Inbox,
    /// When the last accepted message arrived (UNIX ns; 0 before the first).
    pub received_ns: i64,
}

/// Samples a receiver keeps between two reads; older ones are overwritten.
pub const RECEIVE_RING: usize = 256;

impl Receiver {
    pub fn new(session: &Session, prefix: &str, topic: Topic, token: u64) -> Result<Self> {
        let (sender, ring) = arrivals(RECEIVE_RING);
        let subscriber = session
            .declare_subscriber(topic.key(prefix))
            .callback(move |sample| sender.push(sample))
            .wait()
            .map_err(|e| anyhow!("cannot subscribe to {}: {e}", topic.suffix()))?;
        Ok(Self {
            _subscriber: subscriber,
            ring,
            inbox: Inbox::new(topic, token),
            received_ns: 0,
        })
    }

    fn accept(&mut self, arrival: Arrival<Sample>) -> Option<Message> {
        let m = self.inbox.accept(&arrival.value.payload().to_bytes())?;
        self.received_ns = arrival.received_ns;
        Some(m)
    }

    /// The next accepted message received before `deadline`, or `None` once it has passed.
    pub fn next_before(&mut self, deadline: Instant) -> Option<Message> {
        self.next_before_spinning(deadline, Instant::now())
    }

    /// As [`Self::next_before`], polling instead of sleeping until `spin_until` (see
    /// [`crate::arrivals`]).
    pub fn next_before_spinning(
        &mut self,
        deadline: Instant,
        spin_until: Instant,
    ) -> Option<Message> {
        loop {
            let arrival = self.ring.take_before(deadline, spin_until)?;
            if let Some(m) = self.accept(arrival) {
                return Some(m);
            }
        }
    }

    /// The next accepted message already received, if any.
    pub fn try_next(&mut self) -> Option<Message> {
        loop {
            let arrival = self.ring.try_take()?;
            if let Some(m) = self.accept(arrival) {
                return Some(m);
            }
        }
    }

    /// The newest accepted message already received (the others are checked and counted).
    pub fn latest(&mut self) -> Option<Message> {
        let mut newest = None;
        while let Some(m) = self.try_next() {
            newest = Some(m);
        }
        newest
    }
}
