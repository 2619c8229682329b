//! Key expressions, liveliness tokens and attachments as `rmw_zenoh` lays them out.
//!
//! - Data: `<domain>/<topic without leading '/'>/<DDS type name>/<RIHS01 type hash>`, e.g.
//!   `0/robot_0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…`.
//! - Graph: every node, publisher and subscription declares a liveliness token
//!   `@ros2_lv/<domain>/<zenoh session id>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node name>[/<topic>/<type>/<hash>/<qos>]`
//!   with every `/` inside a name written as `%`; `ros2 node list` and `ros2 topic list` are built
//!   from these.
//! - Every sample carries a 33-byte attachment, written with zenoh-ext's serializer as
//!   `rmw_zenoh_cpp/src/detail/attachment_helpers.cpp` (`AttachmentData::serialize_to_zbytes`)
//!   writes it: sequence number (i64 LE), source timestamp (i64 LE, wall-clock ns since the Unix
//!   epoch) and the publisher's GID as a `std::array<uint8_t, 16>`, which zenoh-ext serializes as
//!   a sequence — its length first (LEB128 `0x10`), then the 16 bytes.
//! - The GID is the XXH3-128 hash of the endpoint's liveliness token, low 64 bits first
//!   (`rmw_zenoh_cpp/src/detail/liveliness_utils.cpp`, `Entity::Entity`: `simplified_XXH3_128bits`
//!   of the key expression, `low64` then `high64` copied into the GID on a little-endian host).

use zenoh::bytes::ZBytes;
use zenoh_ext::{ZDeserializer, ZSerializer};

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

/// `<domain>/<topic…>/<dds type>/<hash>` → (`/topic`, ROS type) when the type is one the runtime
/// speaks and the hash is its own; `None` for any other key.
pub fn parse_topic_key(key: &str) -> Option<(String, String)> {
    let mut chunks: Vec<&str> = key.split('/').collect();
    let hash_chunk = chunks.pop()?;
    let dds = chunks.pop()?;
    if chunks.len() < 2 || chunks.iter().any(|c| c.is_empty()) {
        return None;
    }
    let type_name = super::hash::ros_type_name(dds)?;
    if super::hash::described_types().all(|t| t != type_name) || type_hash(&type_name) != hash_chunk
    {
        return None;
    }
    Some((format!("/{}", chunks[1..].join("/")), type_name))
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

/// An endpoint's 16-byte GID as `rmw_zenoh` computes it: XXH3-128 of its liveliness token,
/// the low 64 bits then the high 64 bits, each little-endian.
pub fn gid(token: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

/// The length of an attachment as `rmw_zenoh` writes it.
pub const ATTACHMENT_LEN: usize = 33;

/// Nanoseconds since the Unix epoch now (the wall clock `rmw_zenoh` stamps samples with).
pub fn wall_clock_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos().min(i64::MAX as u128) as i64)
}

/// The per-sample attachment `rmw_zenoh` writes and expects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number (from 1).
    pub sequence_number: i64,
    /// When the sample was published: wall-clock nanoseconds since the Unix epoch.
    pub source_timestamp_ns: i64,
    /// The publisher's GID.
    pub source_gid: [u8; 16],
}

impl Attachment {
    /// Serialized as `rmw_zenoh` does (33 bytes).
    pub fn to_zbytes(&self) -> ZBytes {
        let mut serializer = ZSerializer::new();
        serializer.serialize(self.sequence_number);
        serializer.serialize(self.source_timestamp_ns);
        serializer.serialize(self.source_gid);
        serializer.finish()
    }

    /// Its bytes (33).
    pub fn to_bytes(&self) -> Vec<u8> {
        self.to_zbytes().to_bytes().into_owned()
    }

    /// Reads one as `rmw_zenoh`'s `AttachmentData(const zenoh::Bytes &)` does: two i64 and a
    /// 16-byte array with its length first; like it, bytes after those are ignored. `None` when
    /// the bytes do not hold that (too short, a GID length other than 16).
    pub fn from_zbytes(bytes: &ZBytes) -> Option<Self> {
        let mut deserializer = ZDeserializer::new(bytes);
        Some(Self {
            sequence_number: deserializer.deserialize::<i64>().ok()?,
            source_timestamp_ns: deserializer.deserialize::<i64>().ok()?,
            source_gid: deserializer.deserialize::<[u8; 16]>().ok()?,
        })
    }

    /// [`Self::from_zbytes`] of a byte slice.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        Self::from_zbytes(&ZBytes::from(bytes.to_vec()))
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
    fn attachments_have_rmw_zenohs_33_byte_layout() {
        let a = Attachment {
            sequence_number: 7,
            source_timestamp_ns: 1_766_000_000_123_456_789,
            source_gid: gid("x"),
        };
        let bytes = a.to_bytes();
        assert_eq!(bytes.len(), ATTACHMENT_LEN);
        assert_eq!(&bytes[..8], &7i64.to_le_bytes());
        assert_eq!(&bytes[8..16], &1_766_000_000_123_456_789i64.to_le_bytes());
        // The GID is a sequence: its length (LEB128) before the 16 bytes.
        assert_eq!(bytes[16], 0x10);
        assert_eq!(&bytes[17..], &a.source_gid);
        assert_eq!(Attachment::from_bytes(&bytes), Some(a));
        // Too short, the old 32-byte layout, a wrong GID length: refused.
        assert_eq!(Attachment::from_bytes(&bytes[..32]), None);
        let mut old = bytes[..16].to_vec();
        old.extend_from_slice(&a.source_gid);
        assert_eq!(Attachment::from_bytes(&old), None);
        let mut wrong_len = bytes.clone();
        wrong_len[16] = 0x0f;
        assert_eq!(Attachment::from_bytes(&wrong_len), None);
        assert_eq!(Attachment::from_bytes(&[]), None);
        // Trailing bytes are ignored, as rmw_zenoh's deserializer ignores them.
        let mut trailing = bytes.clone();
        trailing.push(0);
        assert_eq!(Attachment::from_bytes(&trailing), Some(a));
    }

    #[test]
    fn the_gid_is_xxh3_128_of_the_token_low_half_first() {
        // XXH3-128 of the empty input is 0x99aa06d3014798d86001c324468d497f (xxHash's test
        // vectors): high64 = 0x99aa06d3014798d8, low64 = 0x6001c324468d497f.
        let empty = gid("");
        assert_eq!(&empty[..8], &0x6001_c324_468d_497fu64.to_le_bytes());
        assert_eq!(&empty[8..], &0x99aa_06d3_0147_98d8u64.to_le_bytes());
        assert_ne!(gid("@ros2_lv/0/a/0/1/MP"), gid("@ros2_lv/0/a/0/2/MP"));
    }
}
