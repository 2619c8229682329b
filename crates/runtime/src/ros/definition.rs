//! Message definitions as rosbag2 stores them in a bag (`ros2msg`, rosbag2's
//! `docs/message_definition_encoding.md`): the type's `.msg` text, then every type it uses, each
//! after a line of 80 `=` and a line `MSG: <package>/msg/<Type>`. Viewers that do not know a type
//! (Foxglove, `mcap` tools) decode messages from this text.

/// The `.msg` text of each type the runtime speaks and of everything those use.
const MSG_TEXT: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"),
    (
        "builtin_interfaces/msg/Duration",
        "int32 sec\nuint32 nanosec\n",
    ),
    (
        "std_msgs/msg/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
    ),
    ("std_msgs/msg/String", "string data\n"),
    (
        "std_msgs/msg/ColorRGBA",
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    ),
    (
        "geometry_msgs/msg/Point",
        "float64 x\nfloat64 y\nfloat64 z\n",
    ),
    (
        "geometry_msgs/msg/Vector3",
        "float64 x\nfloat64 y\nfloat64 z\n",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    ),
    (
        "geometry_msgs/msg/Pose",
        "Point position\nQuaternion orientation\n",
    ),
    (
        "geometry_msgs/msg/PoseStamped",
        "std_msgs/Header header\nPose pose\n",
    ),
    (
        "geometry_msgs/msg/Vector3Stamped",
        "std_msgs/Header header\nVector3 vector\n",
    ),
    (
        "geometry_msgs/msg/Twist",
        "Vector3 linear\nVector3 angular\n",
    ),
    (
        "geometry_msgs/msg/TwistStamped",
        "std_msgs/Header header\nTwist twist\n",
    ),
    (
        "geometry_msgs/msg/Transform",
        "Vector3 translation\nQuaternion rotation\n",
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    ),
    (
        "nav_msgs/msg/Path",
        "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    ),
    ("rosgraph_msgs/msg/Clock", "builtin_interfaces/Time clock\n"),
    (
        "sensor_msgs/msg/CompressedImage",
        "std_msgs/Header header\nstring format\nuint8[] data\n",
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        "float32 u\nfloat32 v\n",
    ),
    (
        "visualization_msgs/msg/MeshFile",
        "string filename\nuint8[] data\n",
    ),
    (
        "visualization_msgs/msg/Marker",
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\n\
int32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ARROW_STRIP=12\n\
int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
std_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\n\
UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nMeshFile mesh_file\n\
bool mesh_use_embedded_materials\n",
    ),
    ("visualization_msgs/msg/MarkerArray", "Marker[] markers\n"),
    (
        "tf2_msgs/msg/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
    ),
];

fn text(type_name: &str) -> Option<&'static str> {
    MSG_TEXT
        .iter()
        .find(|(name, _)| *name == type_name)
        .map(|(_, t)| *t)
}

/// The full type name of a field type written in `package` (`Pose` → `geometry_msgs/msg/Pose`,
/// `std_msgs/Header` → `std_msgs/msg/Header`); `None` for a primitive.
fn field_type(package: &str, field: &str) -> Option<String> {
    let base = field.split('[').next().unwrap_or(field);
    const PRIMITIVES: &[&str] = &[
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
        "uint32", "int64", "uint64", "string", "wstring",
    ];
    if PRIMITIVES.contains(&base) {
        return None;
    }
    Some(match base.split_once('/') {
        Some((pkg, name)) => format!("{pkg}/msg/{name}"),
        None => format!("{package}/msg/{base}"),
    })
}

/// Every type `type_name` uses, directly or not, in order of first use (depth first).
fn dependencies(type_name: &str, out: &mut Vec<String>) {
    let package = type_name.split('/').next().unwrap_or_default();
    for line in text(type_name).unwrap_or_default().lines() {
        let Some((field, _)) = line.split_once(' ') else {
            continue;
        };
        // Constants (`int32 SPHERE=2`) use primitive types only.
        if let Some(t) = field_type(package, field) {
            if !out.contains(&t) {
                out.push(t.clone());
                dependencies(&t, out);
            }
        }
    }
}

/// The `ros2msg` definition of `type_name` with everything it uses, or `None` for a type the
/// runtime does not speak.
pub fn ros2msg(type_name: &str) -> Option<String> {
    let mut out = text(type_name)?.to_string();
    let mut used = Vec::new();
    dependencies(type_name, &mut used);
    for t in used {
        out.push_str(&"=".repeat(80));
        out.push_str("\nMSG: ");
        out.push_str(&t);
        out.push('\n');
        out.push_str(text(&t)?);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definitions_carry_every_used_type_once() {
        let path = ros2msg("nav_msgs/msg/Path").unwrap();
        assert!(path.starts_with("std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n"));
        for t in [
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
            "geometry_msgs/msg/PoseStamped",
            "geometry_msgs/msg/Pose",
            "geometry_msgs/msg/Point",
            "geometry_msgs/msg/Quaternion",
        ] {
            assert_eq!(
                path.matches(&format!("\nMSG: {t}\n")).count(),
                1,
                "{t}: {path}"
            );
        }
        let markers = ros2msg("visualization_msgs/msg/MarkerArray").unwrap();
        assert!(markers.contains("\nMSG: visualization_msgs/msg/UVCoordinate\n"));
        assert!(markers.contains("\nMSG: sensor_msgs/msg/CompressedImage\n"));
        assert!(ros2msg("geometry_msgs/msg/Wrench").is_none());
        // Every described type has a definition (the two tables agree).
        for t in super::super::hash::described_types() {
            assert!(ros2msg(t).is_some(), "{t}");
        }
    }
}
