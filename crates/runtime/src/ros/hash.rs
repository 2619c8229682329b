//! ROS 2 type hashes (RIHS01, REP-2011) of the messages in [`super::msg`], computed from their
//! type descriptions the way `rosidl_generator_type_description` does: the description and every
//! referenced description (sorted by name), default values left out, as JSON with `", "` and
//! `": "` separators, hashed with SHA-256. `rmw_zenoh` puts the hash in every key expression,
//! so a ROS 2 node only matches topics whose hash equals its own.

use std::fmt::Write;

use sha2::{Digest, Sha256};

/// One field of a type description.
struct Field {
    name: &'static str,
    /// `type_description_interfaces/msg/FieldType` id: 1 nested, 3 uint8, 6 int32, 7 uint32,
    /// 10 float, 11 double, 15 bool, 17 string; + 144 for an unbounded sequence.
    type_id: u8,
    nested: &'static str,
}

const fn f(name: &'static str, type_id: u8, nested: &'static str) -> Field {
    Field {
        name,
        type_id,
        nested,
    }
}

const DOUBLE: u8 = 11;
const FLOAT: u8 = 10;
const BOOL: u8 = 15;
const STRING: u8 = 17;
const NESTED: u8 = 1;
/// An unbounded sequence of a nested type (1 + 144).
const NESTED_SEQUENCE: u8 = 145;
/// An unbounded sequence of uint8 (3 + 144).
const BYTES: u8 = 147;

/// The individual type descriptions of every message used and everything they contain.
const TYPES: &[(&str, &[Field])] = &[
    (
        "builtin_interfaces/msg/Time",
        &[f("sec", 6, ""), f("nanosec", 7, "")],
    ),
    (
        "std_msgs/msg/Header",
        &[
            f("stamp", NESTED, "builtin_interfaces/msg/Time"),
            f("frame_id", 17, ""),
        ],
    ),
    ("std_msgs/msg/String", &[f("data", 17, "")]),
    (
        "geometry_msgs/msg/Point",
        &[f("x", DOUBLE, ""), f("y", DOUBLE, ""), f("z", DOUBLE, "")],
    ),
    (
        "geometry_msgs/msg/Vector3",
        &[f("x", DOUBLE, ""), f("y", DOUBLE, ""), f("z", DOUBLE, "")],
    ),
    (
        "geometry_msgs/msg/Quaternion",
        &[
            f("x", DOUBLE, ""),
            f("y", DOUBLE, ""),
            f("z", DOUBLE, ""),
            f("w", DOUBLE, ""),
        ],
    ),
    (
        "geometry_msgs/msg/Pose",
        &[
            f("position", NESTED, "geometry_msgs/msg/Point"),
            f("orientation", NESTED, "geometry_msgs/msg/Quaternion"),
        ],
    ),
    (
        "geometry_msgs/msg/PoseStamped",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("pose", NESTED, "geometry_msgs/msg/Pose"),
        ],
    ),
    (
        "geometry_msgs/msg/Vector3Stamped",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("vector", NESTED, "geometry_msgs/msg/Vector3"),
        ],
    ),
    (
        "geometry_msgs/msg/Twist",
        &[
            f("linear", NESTED, "geometry_msgs/msg/Vector3"),
            f("angular", NESTED, "geometry_msgs/msg/Vector3"),
        ],
    ),
    (
        "geometry_msgs/msg/TwistStamped",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("twist", NESTED, "geometry_msgs/msg/Twist"),
        ],
    ),
    (
        "nav_msgs/msg/Path",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("poses", 145, "geometry_msgs/msg/PoseStamped"),
        ],
    ),
    (
        "rosgraph_msgs/msg/Clock",
        &[f("clock", NESTED, "builtin_interfaces/msg/Time")],
    ),
    (
        "builtin_interfaces/msg/Duration",
        &[f("sec", 6, ""), f("nanosec", 7, "")],
    ),
    (
        "std_msgs/msg/ColorRGBA",
        &[
            f("r", FLOAT, ""),
            f("g", FLOAT, ""),
            f("b", FLOAT, ""),
            f("a", FLOAT, ""),
        ],
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("format", STRING, ""),
            f("data", BYTES, ""),
        ],
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        &[f("u", FLOAT, ""), f("v", FLOAT, "")],
    ),
    (
        "visualization_msgs/msg/MeshFile",
        &[f("filename", STRING, ""), f("data", BYTES, "")],
    ),
    (
        "visualization_msgs/msg/Marker",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("ns", STRING, ""),
            f("id", 6, ""),
            f("type", 6, ""),
            f("action", 6, ""),
            f("pose", NESTED, "geometry_msgs/msg/Pose"),
            f("scale", NESTED, "geometry_msgs/msg/Vector3"),
            f("color", NESTED, "std_msgs/msg/ColorRGBA"),
            f("lifetime", NESTED, "builtin_interfaces/msg/Duration"),
            f("frame_locked", BOOL, ""),
            f("points", NESTED_SEQUENCE, "geometry_msgs/msg/Point"),
            f("colors", NESTED_SEQUENCE, "std_msgs/msg/ColorRGBA"),
            f("texture_resource", STRING, ""),
            f("texture", NESTED, "sensor_msgs/msg/CompressedImage"),
            f(
                "uv_coordinates",
                NESTED_SEQUENCE,
                "visualization_msgs/msg/UVCoordinate",
            ),
            f("text", STRING, ""),
            f("mesh_resource", STRING, ""),
            f("mesh_file", NESTED, "visualization_msgs/msg/MeshFile"),
            f("mesh_use_embedded_materials", BOOL, ""),
        ],
    ),
    (
        "visualization_msgs/msg/MarkerArray",
        &[f(
            "markers",
            NESTED_SEQUENCE,
            "visualization_msgs/msg/Marker",
        )],
    ),
    (
        "geometry_msgs/msg/Transform",
        &[
            f("translation", NESTED, "geometry_msgs/msg/Vector3"),
            f("rotation", NESTED, "geometry_msgs/msg/Quaternion"),
        ],
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        &[
            f("header", NESTED, "std_msgs/msg/Header"),
            f("child_frame_id", STRING, ""),
            f("transform", NESTED, "geometry_msgs/msg/Transform"),
        ],
    ),
    (
        "tf2_msgs/msg/TFMessage",
        &[f(
            "transforms",
            NESTED_SEQUENCE,
            "geometry_msgs/msg/TransformStamped",
        )],
    ),
];

/// Every type with a description here.
pub fn described_types() -> impl Iterator<Item = &'static str> {
    TYPES.iter().map(|(name, _)| *name)
}

fn fields(type_name: &str) -> &'static [Field] {
    TYPES
        .iter()
        .find(|(name, _)| *name == type_name)
        .map(|(_, fields)| *fields)
        .unwrap_or_else(|| panic!("no type description for {type_name}"))
}

fn write_description(json: &mut String, type_name: &str) {
    write!(json, "{{\"type_name\": \"{type_name}\", \"fields\": [").expect("string");
    for (i, field) in fields(type_name).iter().enumerate() {
        if i > 0 {
            json.push_str(", ");
        }
        write!(
            json,
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"{}\"}}}}",
            field.name, field.type_id, field.nested
        )
        .expect("string");
    }
    json.push_str("]}");
}

/// Every type `type_name` refers to, directly or not, sorted by name.
fn references(type_name: &str) -> Vec<&'static str> {
    let mut found: Vec<&'static str> = Vec::new();
    let mut queue: Vec<&'static str> = fields(type_name)
        .iter()
        .filter(|f| !f.nested.is_empty())
        .map(|f| f.nested)
        .collect();
    while let Some(t) = queue.pop() {
        if !found.contains(&t) {
            found.push(t);
            queue.extend(
                fields(t)
                    .iter()
                    .filter(|f| !f.nested.is_empty())
                    .map(|f| f.nested),
            );
        }
    }
    found.sort_unstable();
    found
}

/// The RIHS01 hash of `type_name` (e.g. `geometry_msgs/msg/Twist`): `RIHS01_<64 hex digits>`.
/// Panics for a type not described here (a programming error).
pub fn type_hash(type_name: &str) -> String {
    let mut json = String::from("{\"type_description\": ");
    write_description(&mut json, type_name);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (i, r) in references(type_name).iter().enumerate() {
        if i > 0 {
            json.push_str(", ");
        }
        write_description(&mut json, r);
    }
    json.push_str("]}");
    let digest = Sha256::digest(json.as_bytes());
    let mut out = String::from("RIHS01_");
    for byte in digest {
        write!(out, "{byte:02x}").expect("string");
    }
    out
}

/// The DDS-style name `rmw_zenoh` uses in keys: `geometry_msgs/msg/Twist` →
/// `geometry_msgs::msg::dds_::Twist_`.
pub fn dds_type_name(type_name: &str) -> String {
    let mut parts: Vec<&str> = type_name.split('/').collect();
    let last = parts.pop().unwrap_or_default();
    format!("{}::dds_::{last}_", parts.join("::"))
}

/// The ROS name of a DDS-style name: `geometry_msgs::msg::dds_::Twist_` →
/// `geometry_msgs/msg/Twist`; `None` for anything else.
pub fn ros_type_name(dds: &str) -> Option<String> {
    let (front, name) = dds.rsplit_once("::dds_::")?;
    let name = name.strip_suffix('_')?;
    let (package, kind) = front.split_once("::")?;
    (!package.is_empty() && !name.is_empty() && !kind.contains(':'))
        .then(|| format!("{package}/{kind}/{name}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hashes as ROS 2 (Jazzy and later) reports them, e.g. by `ros2 topic info -v`.
    #[test]
    fn the_hashes_equal_the_published_ros_2_hashes() {
        for (name, published) in [
            (
                "geometry_msgs/msg/Twist",
                "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
            ),
            (
                "geometry_msgs/msg/PoseStamped",
                "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
            ),
            (
                "nav_msgs/msg/Path",
                "RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b",
            ),
            (
                "std_msgs/msg/String",
                "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
            ),
            // These as `rosbags` (PyPI, its ROS 2 Jazzy type store) computes them.
            (
                "geometry_msgs/msg/TwistStamped",
                "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
            ),
            (
                "visualization_msgs/msg/MarkerArray",
                "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
            ),
            (
                "tf2_msgs/msg/TFMessage",
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
        ] {
            assert_eq!(type_hash(name), published, "{name}");
        }
    }

    #[test]
    fn dds_names_are_mangled_as_rmw_zenoh_does() {
        assert_eq!(
            dds_type_name("geometry_msgs/msg/Twist"),
            "geometry_msgs::msg::dds_::Twist_"
        );
        assert_eq!(
            dds_type_name("nav_msgs/msg/Path"),
            "nav_msgs::msg::dds_::Path_"
        );
        for t in described_types() {
            assert_eq!(ros_type_name(&dds_type_name(t)).as_deref(), Some(t));
        }
        assert_eq!(ros_type_name("geometry_msgs::Twist"), None);
        assert_eq!(ros_type_name("::dds_::Twist_"), None);
    }
}
