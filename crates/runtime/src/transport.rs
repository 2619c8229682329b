//! zenoh sessions and typed ROS 2 endpoints.
//!
//! A session runs in peer mode with multicast scouting **off** and explicit endpoints only
//! (`tcp/127.0.0.1:PORT` by default and in tests): nothing is sent anywhere the configuration
//! does not name. A zenoh configuration file can replace the defaults for a real deployment
//! through a zenoh router (`--zenoh-config`); the multicast rule is applied on top of it.

use std::cell::Cell;
use std::marker::PhantomData;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher as ZPublisher, Subscriber as ZSubscriber};
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::ros::keys::{self, Attachment, EntityKind, NodeIdentity, Qos};
use crate::ros::msg::{self, Message};

/// Why the runtime could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// zenoh refused (configuration, endpoint, session).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// A setting is out of range; `field` names the option's field (`idle_timeout_s`).
    #[error("{field}: {reason}")]
    Invalid {
        /// The option's field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// Anything else, said in words.
    #[error("{0}")]
    Other(String),
}

impl RuntimeError {
    pub(crate) fn zenoh(e: impl std::fmt::Display) -> Self {
        Self::Zenoh(e.to_string())
    }
}

/// Checks a timeout flag: finite, above 0 and at most `max_s` (a NaN would never expire and a
/// huge value cannot become a `Duration`).
pub(crate) fn check_timeout(field: &str, value_s: f64, max_s: f64) -> Result<()> {
    if value_s > 0.0 && value_s <= max_s {
        Ok(())
    } else {
        Err(RuntimeError::Invalid {
            field: field.into(),
            reason: format!("must be in (0, {max_s}] s, got {value_s}"),
        })
    }
}

/// Results of this crate.
pub type Result<T, E = RuntimeError> = std::result::Result<T, E>;

/// Where a session listens and what it connects to.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Endpoints {
    /// Endpoints to listen on (default `tcp/127.0.0.1:0`: loopback, any free port).
    pub listen: Vec<String>,
    /// Endpoints to connect to (e.g. the arena's, or a zenoh router's `tcp/HOST:7447`).
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5) to start from.
    pub config_file: Option<PathBuf>,
    /// The ROS domain id (the first key chunk).
    pub domain_id: u32,
}

impl Endpoints {
    /// The zenoh configuration: the file's or the default, in peer mode, multicast scouting off,
    /// these endpoints.
    pub fn config(&self) -> Result<zenoh::Config> {
        let mut config = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| RuntimeError::Invalid {
                field: "config_file".into(),
                reason: format!("{}: {e}", path.display()),
            })?,
            None => {
                let mut c = zenoh::Config::default();
                c.insert_json5("mode", "\"peer\"")
                    .map_err(RuntimeError::zenoh)?;
                c
            }
        };
        // Never multicast: it would send to a group address, not a named endpoint.
        config
            .insert_json5("scouting/multicast/enabled", "false")
            .map_err(RuntimeError::zenoh)?;
        let listen = if self.listen.is_empty() && self.config_file.is_none() {
            vec!["tcp/127.0.0.1:0".to_string()]
        } else {
            self.listen.clone()
        };
        for (key, list) in [
            ("listen/endpoints", &listen),
            ("connect/endpoints", &self.connect),
        ] {
            if !list.is_empty() {
                let json = serde_json::to_string(list).expect("strings");
                config
                    .insert_json5(key, &json)
                    .map_err(|e| RuntimeError::Invalid {
                        field: key.to_string(),
                        reason: e.to_string(),
                    })?;
            }
        }
        Ok(config)
    }

    /// Opens a session.
    pub fn open(&self) -> Result<Session> {
        zenoh::open(self.config()?)
            .wait()
            .map_err(RuntimeError::zenoh)
    }
}

/// A ROS 2 node over a zenoh session: it declares its liveliness tokens and hands out typed
/// publishers and subscribers on `rmw_zenoh` keys.
pub struct Node {
    session: Session,
    identity: NodeIdentity,
    next_entity: u32,
    _token: LivelinessToken,
}

impl Node {
    /// A node called `name` on `session` in `domain`.
    pub fn new(session: Session, domain: u32, name: &str) -> Result<Self> {
        let identity = NodeIdentity {
            domain,
            zid: session.zid().to_string(),
            node_id: 0,
            name: name.to_string(),
        };
        let token = session
            .liveliness()
            .declare_token(identity.node_token())
            .wait()
            .map_err(RuntimeError::zenoh)?;
        Ok(Self {
            session,
            identity,
            next_entity: 1,
            _token: token,
        })
    }

    /// The node's graph identity.
    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }

    /// The session.
    pub fn session(&self) -> &Session {
        &self.session
    }

    fn endpoint_token(
        &mut self,
        kind: EntityKind,
        topic: &str,
        type_name: &str,
    ) -> Result<(String, LivelinessToken)> {
        let id = self.next_entity;
        self.next_entity += 1;
        let token = self
            .identity
            .endpoint_token(id, kind, topic, type_name, Qos::default());
        let declared = self
            .session
            .liveliness()
            .declare_token(token.clone())
            .wait()
            .map_err(RuntimeError::zenoh)?;
        Ok((token, declared))
    }

    /// A publisher of `M` on `topic` (e.g. `/robot_0/cmd_vel`) for `traffic`.
    pub fn publisher<M: Message>(&mut self, topic: &str, traffic: Traffic) -> Result<Publisher<M>> {
        let key = keys::topic_key(self.identity.domain, topic, M::TYPE_NAME);
        let priority = match traffic {
            Traffic::Control => zenoh::qos::Priority::InteractiveHigh,
            Traffic::Telemetry => zenoh::qos::Priority::DataLow,
        };
        // Drop, never block, when a peer's queue is full (as `rmw_zenoh` does for keep-last
        // publishers): a slow viewer loses samples instead of stalling a robot's loop. Not
        // `express`: each express sample takes a whole batch of the two a priority queues, so a
        // step's burst of poses would overflow the queue and be dropped.
        let inner = self
            .session
            .declare_publisher(key)
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .priority(priority)
            .wait()
            .map_err(RuntimeError::zenoh)?;
        let (token, declared) = self.endpoint_token(EntityKind::Publisher, topic, M::TYPE_NAME)?;
        Ok(Publisher {
            inner,
            sequence: 0,
            gid: keys::gid(&token),
            _token: declared,
            _message: PhantomData,
        })
    }

    /// A subscription to `M` on one `topic` (no wildcard).
    pub fn subscriber<M: Message>(&mut self, topic: &str) -> Result<Subscriber<M>> {
        if topic.contains('*') {
            return Err(RuntimeError::Other(format!(
                "{topic}: a wildcard subscription must name the topics it announces (subscriber_on)"
            )));
        }
        self.subscriber_on(topic, &[topic.to_string()])
    }

    /// One subscription to `M` on `pattern`, which may hold `*` for one name chunk (e.g.
    /// `/mocap/*/pose`). ROS 2 has no wildcard subscriptions, so the graph is told of one
    /// subscription per topic in `announced` (e.g. every body's `/mocap/<body>/pose`), so that
    /// `ros2 topic info` counts this node as a subscriber of each.
    pub fn subscriber_on<M: Message>(
        &mut self,
        pattern: &str,
        announced: &[String],
    ) -> Result<Subscriber<M>> {
        let key = keys::topic_key(self.identity.domain, pattern, M::TYPE_NAME);
        // A ring, not a FIFO: a flood on one topic pushes out its own oldest samples instead of
        // blocking the session's receive path (and with it every other subscription).
        let inner = self
            .session
            .declare_subscriber(key)
            .with(RingChannel::new(SUBSCRIPTION_QUEUE))
            .wait()
            .map_err(RuntimeError::zenoh)?;
        let mut tokens = Vec::with_capacity(announced.len());
        for topic in announced {
            tokens.push(
                self.endpoint_token(EntityKind::Subscription, topic, M::TYPE_NAME)?
                    .1,
            );
        }
        Ok(Subscriber {
            inner,
            malformed: Cell::new(0),
            _tokens: tokens,
            _message: PhantomData,
        })
    }
}

/// What a publisher carries, which sets its priority under load.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Traffic {
    /// Commands, the clock, motion capture, goals: high priority, ahead of any telemetry.
    Control,
    /// Plans, predictions, status, visualization: low priority.
    Telemetry,
}

/// A typed publisher that adds `rmw_zenoh`'s attachment to every sample.
pub struct Publisher<M> {
    inner: ZPublisher<'static>,
    sequence: i64,
    gid: [u8; 16],
    _token: LivelinessToken,
    _message: PhantomData<fn(&M)>,
}

impl<M: Message> Publisher<M> {
    /// Publishes `message` with `rmw_zenoh`'s attachment: the next sequence number, the wall
    /// clock now and this publisher's GID.
    pub fn put(&mut self, message: &M) -> Result<()> {
        self.sequence += 1;
        let attachment = Attachment {
            sequence_number: self.sequence,
            source_timestamp_ns: keys::wall_clock_ns(),
            source_gid: self.gid,
        };
        self.inner
            .put(msg::encode(message))
            .attachment(attachment.to_zbytes())
            .wait()
            .map_err(RuntimeError::zenoh)
    }

    /// This publisher's GID (as in its samples' attachments).
    pub fn gid(&self) -> [u8; 16] {
        self.gid
    }
}

/// A message as received.
#[derive(Clone, Debug)]
pub struct Received<M> {
    /// The decoded message.
    pub message: M,
    /// The topic it came on (without the leading `/`).
    pub topic: String,
    /// The sample's attachment, when it carried a well-formed one.
    pub attachment: Option<Attachment>,
    /// When it was taken off the channel.
    pub received_at: Instant,
}

/// Samples a subscription keeps before it drops its oldest (per subscription).
pub const SUBSCRIPTION_QUEUE: usize = 4096;

/// A typed subscription; samples wait in a bounded ring until taken (the oldest are dropped when
/// it is full).
pub struct Subscriber<M> {
    inner: ZSubscriber<RingChannelHandler<Sample>>,
    malformed: Cell<usize>,
    _tokens: Vec<LivelinessToken>,
    _message: PhantomData<fn() -> M>,
}

impl<M: Message> Subscriber<M> {
    /// Samples dropped so far because their payload did not decode as `M`.
    pub fn malformed(&self) -> usize {
        self.malformed.get()
    }

    fn decode(&self, sample: Sample) -> Option<Received<M>> {
        let payload = sample.payload().to_bytes();
        // A malformed sample is dropped and counted, not fatal: the sender may be any ROS node.
        let Ok(message) = msg::decode::<M>(&payload) else {
            self.malformed.set(self.malformed.get() + 1);
            return None;
        };
        let key = sample.key_expr().as_str();
        // `<domain>/<topic…>/<type>/<hash>`: the topic is what lies between.
        let mut chunks: Vec<&str> = key.split('/').collect();
        chunks.truncate(chunks.len().saturating_sub(2));
        let topic = chunks.get(1..).map(|c| c.join("/")).unwrap_or_default();
        Some(Received {
            message,
            topic,
            attachment: sample.attachment().and_then(Attachment::from_zbytes),
            received_at: Instant::now(),
        })
    }

    /// The next message, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Received<M>> {
        let deadline = Instant::now() + timeout;
        loop {
            let sample = self.inner.recv_deadline(deadline).ok().flatten()?;
            if let Some(r) = self.decode(sample) {
                return Some(r);
            }
        }
    }

    /// The next message if one is waiting.
    pub fn try_recv(&self) -> Option<Received<M>> {
        loop {
            let sample = self.inner.try_recv().ok().flatten()?;
            if let Some(r) = self.decode(sample) {
                return Some(r);
            }
        }
    }
}
