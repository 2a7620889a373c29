//! What a node does with each received buffer: decode it, check the run's token and the
//! sequence, and count what it drops. Nothing dropped is ever applied.

use serde::Serialize;

use crate::codec::{decode, DecodeError};
use crate::protocol::{Message, Topic};

/// Counts of dropped messages on one topic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct DropCounts {
    /// Accepted and passed on.
    pub accepted: u64,
    /// Not a message of this layout (length, magic, kind, count, non-finite value).
    pub malformed: u64,
    /// A message of another protocol version.
    pub wrong_version: u64,
    /// A message of another topic on this key.
    pub wrong_topic: u64,
    /// Without this run's token: another run or a peer that was not started with this one.
    pub foreign: u64,
    /// The same sequence number as the last one accepted.
    pub duplicated: u64,
    /// A sequence number below the last one accepted.
    pub out_of_order: u64,
}

impl DropCounts {
    /// All messages dropped.
    pub fn dropped(&self) -> u64 {
        self.malformed
            + self.wrong_version
            + self.wrong_topic
            + self.foreign
            + self.duplicated
            + self.out_of_order
    }
}

/// The receiving end of one topic.
#[derive(Debug, Clone)]
pub struct Inbox {
    topic: Topic,
    token: u64,
    last_seq: Option<u64>,
    pub counts: DropCounts,
}

impl Inbox {
    /// Accepts only `topic`'s messages carrying `token`.
    pub fn new(topic: Topic, token: u64) -> Self {
        Self {
            topic,
            token,
            last_seq: None,
            counts: DropCounts::default(),
        }
    }

    pub fn topic(&self) -> Topic {
        self.topic
    }

    /// The message in `bytes` if it is well formed, of this run, and newer than the last one
    /// accepted; otherwise counts why and returns `None`.
    pub fn accept(&mut self, bytes: &[u8]) -> Option<Message> {
        let message = match decode(bytes) {
            Ok(m) => m,
            Err(DecodeError::Version { .. }) => {
                self.counts.wrong_version += 1;
                return None;
            }
            Err(_) => {
                self.counts.malformed += 1;
                return None;
            }
        };
        if message.body.topic() != self.topic {
            self.counts.wrong_topic += 1;
            return None;
        }
        if message.header.token != self.token {
            self.counts.foreign += 1;
            return None;
        }
        let seq = message.header.seq;
        match self.last_seq {
            Some(last) if seq == last => {
                self.counts.duplicated += 1;
                return None;
            }
            Some(last) if seq < last => {
                self.counts.out_of_order += 1;
                return None;
            }
            _ => {}
        }
        self.last_seq = Some(seq);
        self.counts.accepted += 1;
        Some(message)
    }
}
