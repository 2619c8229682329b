//! What RViz and Foxglove draw with no extra node: the scene as a
//! `visualization_msgs/MarkerArray` (robots as spheres of their radius, walkers as their
//! ellipsoids, goals as cubes, plans and predictions as line strips) and `tf2_msgs/TFMessage`
//! (`world` → every body). All in the `world` frame, metres.

use swarmcast_core::world::Vec3;

use crate::ros::msg::{
    ColorRgba, Header, Marker, MarkerArray, Point, Pose, Quaternion, TfMessage, Transform,
    TransformStamped, Vector3,
};

pub use crate::ros::msg::WORLD_FRAME;

/// A body seen by motion capture, for the scene.
#[derive(Clone, Debug)]
pub struct Body {
    /// Its name (`robot_0`, `person_1`): the marker namespace's tail and the TF child frame.
    pub name: String,
    /// Position (m).
    pub position_m: Vec3,
    /// Orientation.
    pub orientation: Quaternion,
    /// Semi-axes of its ellipsoid (m); a robot's are its radius thrice.
    pub semi_axes_m: Vec3,
}

fn color(r: f32, g: f32, b: f32, a: f32) -> ColorRgba {
    ColorRgba { r, g, b, a }
}

/// The palette's `i`-th colour (robots and their lines share it).
fn robot_color(i: usize, alpha: f32) -> ColorRgba {
    const PALETTE: [(f32, f32, f32); 6] = [
        (0.12, 0.47, 0.71),
        (1.0, 0.5, 0.05),
        (0.17, 0.63, 0.17),
        (0.84, 0.15, 0.16),
        (0.58, 0.4, 0.74),
        (0.55, 0.34, 0.29),
    ];
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    color(r, g, b, alpha)
}

fn marker(t_s: f64, ns: &str, id: i32, kind: i32) -> Marker {
    Marker {
        header: Header::world(t_s),
        ns: ns.into(),
        id,
        kind,
        action: Marker::ADD,
        pose: Pose::default(),
        ..Marker::default()
    }
}

/// The arena's scene at `t_s`: `robots` (spheres, the i-th robot's colour), `people` (grey
/// ellipsoids) and each robot's goal (a small cube of its colour).
pub fn arena_markers(t_s: f64, robots: &[Body], people: &[Body], goals: &[Vec3]) -> MarkerArray {
    let mut markers = Vec::with_capacity(robots.len() * 2 + people.len());
    for (i, body) in robots.iter().enumerate() {
        let mut m = marker(t_s, "robots", i as i32, Marker::SPHERE);
        m.pose = Pose {
            position: Point::from(body.position_m),
            orientation: body.orientation,
        };
        m.scale = diameters(body.semi_axes_m);
        m.color = robot_color(i, 0.9);
        markers.push(m);
    }
    for (o, body) in people.iter().enumerate() {
        let mut m = marker(t_s, "people", o as i32, Marker::SPHERE);
        m.pose = Pose {
            position: Point::from(body.position_m),
            orientation: Quaternion::default(),
        };
        m.scale = diameters(body.semi_axes_m);
        m.color = color(0.5, 0.5, 0.5, 0.6);
        markers.push(m);
    }
    for (i, goal) in goals.iter().enumerate() {
        let mut m = marker(t_s, "goals", i as i32, Marker::CUBE);
        m.pose.position = Point::from(*goal);
        m.scale = Vector3 {
            x: 0.15,
            y: 0.15,
            z: 0.15,
        };
        m.color = robot_color(i, 0.8);
        markers.push(m);
    }
    MarkerArray { markers }
}

fn diameters(semi_axes_m: Vec3) -> Vector3 {
    Vector3 {
        x: 2.0 * semi_axes_m[0],
        y: 2.0 * semi_axes_m[1],
        z: 2.0 * semi_axes_m[2],
    }
}

/// A line strip through `points` (m) in robot `robot`'s colour: its plan solid, a prediction
/// faint.
pub fn line_strip(
    t_s: f64,
    ns: &str,
    id: i32,
    robot: usize,
    points: &[Vec3],
    prediction: bool,
) -> Marker {
    let mut m = marker(t_s, ns, id, Marker::LINE_STRIP);
    m.scale.x = if prediction { 0.02 } else { 0.04 };
    m.color = robot_color(robot, if prediction { 0.5 } else { 1.0 });
    m.points = points.iter().map(|p| Point::from(*p)).collect();
    m
}

/// `world` → each body at `t_s`.
pub fn transforms(t_s: f64, bodies: &[Body]) -> TfMessage {
    TfMessage {
        transforms: bodies
            .iter()
            .map(|b| TransformStamped {
                header: Header::world(t_s),
                child_frame_id: b.name.clone(),
                transform: Transform {
                    translation: Vector3 {
                        x: b.position_m[0],
                        y: b.position_m[1],
                        z: b.position_m[2],
                    },
                    rotation: b.orientation,
                },
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spheres_have_the_bodies_sizes_and_lines_their_points() {
        let robot = Body {
            name: "robot_0".into(),
            position_m: [1.0, 2.0, 1.2],
            orientation: Quaternion::default(),
            semi_axes_m: [0.3; 3],
        };
        let person = Body {
            name: "person_0".into(),
            position_m: [0.0, 0.0, 0.9],
            orientation: Quaternion::default(),
            semi_axes_m: [0.4, 0.4, 0.9],
        };
        let scene = arena_markers(
            1.5,
            std::slice::from_ref(&robot),
            std::slice::from_ref(&person),
            &[[3.0, 0.0, 1.2]],
        );
        assert_eq!(scene.markers.len(), 3);
        assert_eq!(scene.markers[0].scale.x, 0.6);
        assert_eq!(scene.markers[1].scale.z, 1.8);
        assert_eq!(scene.markers[2].kind, Marker::CUBE);
        assert!(scene
            .markers
            .iter()
            .all(|m| m.header.frame_id == WORLD_FRAME));
        let line = line_strip(
            1.5,
            "robot_0/plan",
            0,
            0,
            &[[0.0; 3], [1.0, 0.0, 0.0]],
            false,
        );
        assert_eq!(line.points.len(), 2);
        let tf = transforms(1.5, &[robot, person]);
        assert_eq!(tf.transforms[1].child_frame_id, "person_0");
        assert_eq!(tf.transforms[0].transform.translation.y, 2.0);
    }
}
