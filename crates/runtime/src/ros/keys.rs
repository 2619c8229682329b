//! Key expressions, liveliness tokens and attachments as `rmw_zenoh` lays them out.
//!
//! - Data: `<domain>/<topic without leading '/'>/<DDS type name>/<RIHS01 type hash>`, e.g.
//!   `0/robot_0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…`.
//! - Graph: every node, publisher and subscription declares a liveliness token
//!   `@ros2_lv/<domain>/<zenoh session id>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node name>[/<topic>/<type>/<hash>/<qos>]`
//!   with every `/` inside a name written as `%`; `ros2 node list` and `ros2 topic list` are built
//!   from these.
//! - Every sample carries a 32-byte attachment: sequence number (i64), source timestamp (i64,
//!   ns) and the publisher's 16-byte GID, little-endian, as zenoh-ext serializes them.

use sha2::{Digest, Sha256};

use super::hash::{dds_type_name, type_hash};

/// The admin-space prefix of ROS 2 liveliness tokens.
pub const LIVELINESS_PREFIX: &str = "@ros2_lv";

/// `name` with `/` written as `%` (how `rmw_zenoh` keeps names one key chunk).
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// The data key of `topic` (e.g. `/robot_0/cmd_vel`) of ROS type `type_name` in `domain`.
pub fn topic_key(domain: u32, topic: &str, type_name: &str) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.trim_matches('/'),
        dds_type_name(type_name),
        type_hash(type_name)
    )
}

/// Quality of service as the liveliness token encodes it (fields equal to `rmw_zenoh`'s
/// defaults — reliable, volatile, keep-last 42, infinite deadline / lifespan / lease — are
/// left empty).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    /// Best effort instead of reliable.
    pub best_effort: bool,
    /// Keep-last depth.
    pub depth: usize,
}

impl Default for Qos {
    /// ROS 2's default profile: reliable, volatile, keep-last 10.
    fn default() -> Self {
        Self {
            best_effort: false,
            depth: 10,
        }
    }
}

impl Qos {
    /// `reliability:durability:history,depth:deadline_s,ns:lifespan_s,ns:liveliness,lease_s,ns`.
    pub fn to_keyexpr(&self) -> String {
        let reliability = if self.best_effort { "2" } else { "" };
        let depth = if self.depth == 42 {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}::,{depth}:,:,:,,")
    }
}

/// What a liveliness token announces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EntityKind {
    /// A node (`NN`).
    Node,
    /// A publisher (`MP`).
    Publisher,
    /// A subscription (`MS`).
    Subscription,
}

impl EntityKind {
    fn code(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
        }
    }
}

/// A ROS 2 node's identity in the graph (root namespace, default enclave).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeIdentity {
    /// ROS domain id.
    pub domain: u32,
    /// The zenoh session id, as zenoh prints it.
    pub zid: String,
    /// The node's id within its session.
    pub node_id: u32,
    /// The node's name.
    pub name: String,
}

impl NodeIdentity {
    /// The token of the node itself (entity id = node id, kind `NN`).
    pub fn node_token(&self) -> String {
        self.token(self.node_id, EntityKind::Node, None)
    }

    /// The token of entity `id`, a publisher or subscription of `topic` with ROS type
    /// `type_name` and `qos`.
    pub fn endpoint_token(
        &self,
        id: u32,
        kind: EntityKind,
        topic: &str,
        type_name: &str,
        qos: Qos,
    ) -> String {
        self.token(id, kind, Some((topic, type_name, qos)))
    }

    fn token(&self, id: u32, kind: EntityKind, topic: Option<(&str, &str, Qos)>) -> String {
        let mut token = format!(
            "{LIVELINESS_PREFIX}/{}/{}/{}/{id}/{}/%/%/{}",
            self.domain,
            self.zid,
            self.node_id,
            kind.code(),
            mangle(&self.name)
        );
        if let Some((topic, type_name, qos)) = topic {
            token.push_str(&format!(
                "/{}/{}/{}/{}",
                mangle(topic),
                dds_type_name(type_name),
                type_hash(type_name),
                qos.to_keyexpr()
            ));
        }
        token
    }
}

/// A 16-byte endpoint GID: the first half of the SHA-256 of its liveliness token (unique per
/// endpoint, as `rmw_zenoh`'s hash of the token is).
pub fn gid(token: &str) -> [u8; 16] {
    let digest = Sha256::digest(token.as_bytes());
    let mut out = [0u8; 16];
    out.copy_from_slice(&digest[..16]);
    out
}

/// The per-sample attachment `rmw_zenoh` writes and expects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number (from 1).
    pub sequence_number: i64,
    /// When the sample was made (ns): wall-clock time, or in lockstep the simulated time of the
    /// step it belongs to.
    pub source_timestamp_ns: i64,
    /// The publisher's GID.
    pub source_gid: [u8; 16],
}

impl Attachment {
    /// Its 32 bytes.
    pub fn to_bytes(&self) -> [u8; 32] {
        let mut out = [0u8; 32];
        out[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        out[16..].copy_from_slice(&self.source_gid);
        out
    }

    /// Reads one from 32 bytes (`None` for any other length).
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        let bytes: &[u8; 32] = bytes.try_into().ok()?;
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&bytes[16..]);
        Some(Self {
            sequence_number: i64::from_le_bytes(bytes[..8].try_into().ok()?),
            source_timestamp_ns: i64::from_le_bytes(bytes[8..16].try_into().ok()?),
            source_gid: gid,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_tokens_follow_the_rmw_zenoh_layout() {
        assert_eq!(
            topic_key(0, "/robot_0/cmd_vel", "geometry_msgs/msg/Twist"),
            "0/robot_0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        );
        let node = NodeIdentity {
            domain: 0,
            zid: "a1b2".into(),
            node_id: 0,
            name: "swarmcast_robot_0".into(),
        };
        assert_eq!(
            node.node_token(),
            "@ros2_lv/0/a1b2/0/0/NN/%/%/swarmcast_robot_0"
        );
        assert_eq!(
            node.endpoint_token(3, EntityKind::Subscription, "/plan", "nav_msgs/msg/Path", Qos::default()),
            "@ros2_lv/0/a1b2/0/3/MS/%/%/swarmcast_robot_0/%plan/nav_msgs::msg::dds_::Path_/RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b/::,10:,:,:,,"
        );
        let best_effort = Qos {
            best_effort: true,
            depth: 5,
        };
        assert_eq!(best_effort.to_keyexpr(), "2::,5:,:,:,,");
        assert_eq!(
            Qos {
                best_effort: false,
                depth: 42
            }
            .to_keyexpr(),
            "::,:,:,:,,"
        );
    }

    #[test]
    fn attachments_round_trip() {
        let a = Attachment {
            sequence_number: 7,
            source_timestamp_ns: 1_500_000_000,
            source_gid: gid("x"),
        };
        let bytes = a.to_bytes();
        assert_eq!(&bytes[..8], &7i64.to_le_bytes());
        assert_eq!(Attachment::from_bytes(&bytes), Some(a));
        assert_eq!(Attachment::from_bytes(&bytes[..31]), None);
    }
}
