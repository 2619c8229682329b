//! The standard ROS 2 messages the runtime speaks, as serde structs in their CDR field order,
//! with their type names. Encoding: CDR little-endian behind the 4-byte encapsulation header
//! `00 01 00 00`, as `rmw_zenoh` sends them ([`encode`], [`decode`]).

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A ROS 2 message type.
pub trait Message: Serialize + DeserializeOwned {
    /// Its ROS name, e.g. `geometry_msgs/msg/Twist`.
    const TYPE_NAME: &'static str;
}

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// `t` seconds (≥ 0), rounded to the nanosecond.
    pub fn from_seconds(t: f64) -> Self {
        let ns = (t.max(0.0) * 1e9).round() as i64;
        Self {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// In seconds.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// In nanoseconds.
    pub fn nanoseconds(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time of the data.
    pub stamp: Time,
    /// Frame of the data (`world` here).
    pub frame_id: String,
}

/// The fixed frame every message of the runtime is in.
pub const WORLD_FRAME: &str = "world";

impl Header {
    /// Stamped `t_s` (s) in the [`WORLD_FRAME`].
    pub fn world(t_s: f64) -> Self {
        Self {
            stamp: Time::from_seconds(t_s),
            frame_id: WORLD_FRAME.into(),
        }
    }
}

impl From<[f64; 3]> for Point {
    fn from(p: [f64; 3]) -> Self {
        Self {
            x: p[0],
            y: p[1],
            z: p[2],
        }
    }
}

impl PoseStamped {
    /// A pose at `position_m` with `orientation`, stamped `t_s` in the [`WORLD_FRAME`].
    pub fn world(t_s: f64, position_m: [f64; 3], orientation: Quaternion) -> Self {
        Self {
            header: Header::world(t_s),
            pose: Pose {
                position: position_m.into(),
                orientation,
            },
        }
    }
}

/// `geometry_msgs/msg/Point` (m).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// The rotation by `roll` about x, then `pitch` about y (rad), yaw 0 (ZYX convention).
    pub fn from_roll_pitch(roll: f64, pitch: f64) -> Self {
        let (sr, cr) = (roll / 2.0).sin_cos();
        let (sp, cp) = (pitch / 2.0).sin_cos();
        Self {
            x: sr * cp,
            y: cr * sp,
            z: -sr * sp,
            w: cr * cp,
        }
    }

    /// (roll, pitch) of this rotation (rad, ZYX convention).
    pub fn roll_pitch(&self) -> (f64, f64) {
        let Self { x, y, z, w } = *self;
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        (roll, pitch)
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`: one motion-capture sample of a body.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// When and in which frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

impl Message for PoseStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/PoseStamped";
}

/// `geometry_msgs/msg/Vector3Stamped`: here a robot's attitude (roll, pitch, yaw in rad in x,
/// y, z), as the Bebop driver reports it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3Stamped {
    /// When and in which frame.
    pub header: Header,
    /// The vector.
    pub vector: Vector3,
}

impl Message for Vector3Stamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/Vector3Stamped";
}

/// `geometry_msgs/msg/Twist`: a Bebop command in the driver's convention (see `bebop`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear part.
    pub linear: Vector3,
    /// Angular part.
    pub angular: Vector3,
}

impl Message for Twist {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/Twist";
}

/// `geometry_msgs/msg/TwistStamped`: a command with the time of the step it answers (a
/// swarmcast robot stamps it with the simulated time of the `/clock` tick it planned on).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// The step's time; frame of the command.
    pub header: Header,
    /// The command.
    pub twist: Twist,
}

impl Message for TwistStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/TwistStamped";
}

/// `nav_msgs/msg/Path`: a plan or a prediction, for RViz.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Path {
    /// When and in which frame.
    pub header: Header,
    /// The poses.
    pub poses: Vec<PoseStamped>,
}

impl Message for Path {
    const TYPE_NAME: &'static str = "nav_msgs/msg/Path";
}

/// `std_msgs/msg/String`: here a robot's status line (JSON).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RosString {
    /// The text.
    pub data: String,
}

impl Message for RosString {
    const TYPE_NAME: &'static str = "std_msgs/msg/String";
}

/// `rosgraph_msgs/msg/Clock`: the arena's simulated time, one per step (ROS's `/clock`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The time.
    pub clock: Time,
}

impl Message for Clock {
    const TYPE_NAME: &'static str = "rosgraph_msgs/msg/Clock";
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

/// `std_msgs/msg/ColorRGBA` (each in [0, 1]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}

/// `sensor_msgs/msg/CompressedImage` (a marker's texture; empty here).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// When and in which frame.
    pub header: Header,
    /// `jpeg`, `png`, ….
    pub format: String,
    /// The compressed bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile` (a marker's embedded mesh; empty here).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// The file's name.
    pub filename: String,
    /// Its bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker` (ROS 2 Jazzy's layout, with texture and mesh fields).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// When and in which frame.
    pub header: Header,
    /// Namespace: with `id`, what identifies the marker.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape: [`Marker::SPHERE`], [`Marker::LINE_STRIP`], ….
    #[serde(rename = "type")]
    pub kind: i32,
    /// [`Marker::ADD`] (add or modify) or a deletion.
    pub action: i32,
    /// Where (m).
    pub pose: Pose,
    /// Size (m): diameters of a sphere along its axes; x is a line strip's width.
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// How long a viewer keeps it without an update (0: forever).
    pub lifetime: Duration,
    /// Re-transformed with its frame each time it is drawn.
    pub frame_locked: bool,
    /// A line strip's points (m).
    pub points: Vec<Point>,
    /// Per-point colours.
    pub colors: Vec<ColorRgba>,
    /// Texture resource (unused).
    pub texture_resource: String,
    /// Texture (unused).
    pub texture: CompressedImage,
    /// Texture coordinates (unused).
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text (`TEXT_VIEW_FACING`).
    pub text: String,
    /// Mesh resource (unused).
    pub mesh_resource: String,
    /// Embedded mesh (unused).
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials (unused).
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// A cube.
    pub const CUBE: i32 = 1;
    /// A sphere (an ellipsoid with unequal scales).
    pub const SPHERE: i32 = 2;
    /// A line through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Add, or replace the marker of the same namespace and id.
    pub const ADD: i32 = 0;
}

/// `visualization_msgs/msg/MarkerArray`: the scene for RViz and Foxglove.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

impl Message for MarkerArray {
    const TYPE_NAME: &'static str = "visualization_msgs/msg/MarkerArray";
}

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation (m).
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: where `child_frame_id` is in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// When, and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The transform.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage` (`/tf`): `world` → every body.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl Message for TfMessage {
    const TYPE_NAME: &'static str = "tf2_msgs/msg/TFMessage";
}

/// The CDR little-endian encapsulation header (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a payload could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// Not a little-endian CDR payload.
    #[error("not a CDR little-endian payload (header {0:02x?})")]
    Header(Vec<u8>),
    /// The body does not hold the message.
    #[error("malformed {type_name}: {reason}")]
    Body {
        /// The expected type.
        type_name: &'static str,
        /// What went wrong.
        reason: String,
    },
}

/// `message` as a ROS 2 CDR payload.
pub fn encode<M: Message>(message: &M) -> Vec<u8> {
    let body = cdr_encoding::to_vec::<M, byteorder::LittleEndian>(message)
        .expect("these message types always serialize");
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    out
}

/// Bytes a payload may carry after its message: the final alignment padding a CDR writer may
/// add (XCDR's encapsulation options count up to 3; some writers pad to 8).
pub const MAX_TRAILING_PADDING: usize = 7;

/// Decodes a ROS 2 CDR payload (little-endian) of type `M`. A payload with more than
/// [`MAX_TRAILING_PADDING`] bytes after the message is refused: it is not that message (a
/// megabyte of zeros would otherwise read as a pose at the origin).
pub fn decode<M: Message>(payload: &[u8]) -> Result<M, DecodeError> {
    if payload.len() < 4 || payload[..2] != CDR_LE_HEADER[..2] {
        return Err(DecodeError::Header(
            payload[..payload.len().min(4)].to_vec(),
        ));
    }
    let body = &payload[4..];
    let (message, used) =
        cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body).map_err(|e| {
            DecodeError::Body {
                type_name: M::TYPE_NAME,
                reason: e.to_string(),
            }
        })?;
    if body.len() - used.min(body.len()) > MAX_TRAILING_PADDING {
        return Err(DecodeError::Body {
            type_name: M::TYPE_NAME,
            reason: format!("{} bytes after the message", body.len() - used),
        });
    }
    Ok(message)
}

/// Whether `payload` decodes as the runtime's type `type_name` (false for a type it does not
/// speak).
pub fn decodes(type_name: &str, payload: &[u8]) -> bool {
    fn ok<M: Message>(payload: &[u8]) -> bool {
        decode::<M>(payload).is_ok()
    }
    match type_name {
        PoseStamped::TYPE_NAME => ok::<PoseStamped>(payload),
        Vector3Stamped::TYPE_NAME => ok::<Vector3Stamped>(payload),
        Twist::TYPE_NAME => ok::<Twist>(payload),
        TwistStamped::TYPE_NAME => ok::<TwistStamped>(payload),
        Path::TYPE_NAME => ok::<Path>(payload),
        RosString::TYPE_NAME => ok::<RosString>(payload),
        Clock::TYPE_NAME => ok::<Clock>(payload),
        MarkerArray::TYPE_NAME => ok::<MarkerArray>(payload),
        TfMessage::TYPE_NAME => ok::<TfMessage>(payload),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twist_encodes_as_six_little_endian_doubles() {
        let t = Twist {
            linear: Vector3 {
                x: 1.0,
                y: -0.5,
                z: 0.25,
            },
            angular: Vector3::default(),
        };
        let bytes = encode(&t);
        assert_eq!(bytes.len(), 4 + 48);
        assert_eq!(&bytes[4..12], &1.0f64.to_le_bytes());
        assert_eq!(&bytes[12..20], &(-0.5f64).to_le_bytes());
        assert_eq!(decode::<Twist>(&bytes).unwrap(), t);
        assert!(decode::<Twist>(&bytes[..20]).is_err());
        // Padding is allowed; a message followed by more is not that message.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0; 4]);
        assert_eq!(decode::<Twist>(&padded).unwrap(), t);
        padded.extend_from_slice(&[0; 1000]);
        assert!(decode::<Twist>(&padded).is_err());
        assert!(decode::<Twist>(&[1, 0, 0, 0]).is_err());
    }

    #[test]
    fn roll_and_pitch_survive_the_quaternion() {
        for (r, p) in [(0.0, 0.0), (0.2, -0.1), (-0.21, 0.2)] {
            let (r2, p2) = Quaternion::from_roll_pitch(r, p).roll_pitch();
            assert!(
                (r - r2).abs() < 1e-12 && (p - p2).abs() < 1e-12,
                "{r} {p} -> {r2} {p2}"
            );
        }
    }

    #[test]
    fn time_round_trips_to_the_nanosecond() {
        let t = Time::from_seconds(12.345_678_9);
        assert_eq!((t.sec, t.nanosec), (12, 345_678_900));
        assert!((t.seconds() - 12.345_678_9).abs() < 1e-9);
    }
}
