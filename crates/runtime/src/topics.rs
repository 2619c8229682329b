//! Topic names (ROS 2 names; `docs/guide/robots.md` lists them with types, rates and directions).
//!
//! Bodies are named `robot_<i>` and `person_<o>` (robot and obstacle indices of the scenario).

/// Motion capture of one body: `/mocap/<body>/pose` (`geometry_msgs/PoseStamped`).
pub fn mocap(body: &str) -> String {
    format!("/mocap/{body}/pose")
}

/// Every body's motion capture (one wildcard subscription).
pub const MOCAP_ALL: &str = "/mocap/*/pose";

/// A robot's attitude as its driver reports it (`geometry_msgs/Vector3Stamped`: roll, pitch,
/// yaw in rad).
pub fn attitude(robot: &str) -> String {
    format!("/{robot}/attitude")
}

/// A robot's current goal (`geometry_msgs/PoseStamped`).
pub fn goal(robot: &str) -> String {
    format!("/{robot}/goal")
}

/// A robot's command (`geometry_msgs/Twist`, the Bebop driver's convention).
pub fn cmd_vel(robot: &str) -> String {
    format!("/{robot}/cmd_vel")
}

/// A robot's command stamped with the step it answers (`geometry_msgs/TwistStamped`).
pub fn cmd_vel_stamped(robot: &str) -> String {
    format!("/{robot}/cmd_vel_stamped")
}

/// Every robot's plain command (one wildcard subscription).
pub const CMD_VEL_ALL: &str = "/*/cmd_vel";

/// Every robot's stamped command (one wildcard subscription).
pub const CMD_VEL_STAMPED_ALL: &str = "/*/cmd_vel_stamped";

/// The names of `robots` robots and `people` people, robots first (motion-capture bodies).
pub fn body_names(robots: usize, people: usize) -> Vec<String> {
    (0..robots)
        .map(robot_name)
        .chain((0..people).map(person_name))
        .collect()
}

/// A robot's planned positions (`nav_msgs/Path`).
pub fn plan(robot: &str) -> String {
    format!("/{robot}/plan")
}

/// A robot's prediction of one neighbour (`nav_msgs/Path`).
pub fn prediction(robot: &str, body: &str) -> String {
    format!("/{robot}/predictions/{body}")
}

/// A robot's status line (`std_msgs/String`, JSON).
pub fn status(robot: &str) -> String {
    format!("/{robot}/status")
}

/// Every robot's status.
pub const STATUS_ALL: &str = "/*/status";

/// The arena's simulated time, once per step after that step's motion capture
/// (`rosgraph_msgs/Clock`).
pub const CLOCK: &str = "/clock";

/// The scene for RViz and Foxglove (`visualization_msgs/MarkerArray`: robots, people, goals).
pub const SCENE_MARKERS: &str = "/swarmcast/markers";

/// `world` → every body (`tf2_msgs/TFMessage`).
pub const TF: &str = "/tf";

/// A robot's plan and predictions as line strips (`visualization_msgs/MarkerArray`).
pub fn markers(robot: &str) -> String {
    format!("/{robot}/markers")
}

/// The arena's status (`std_msgs/String`, JSON: `{"state": "running" | "finished", …}`).
pub const ARENA_STATUS: &str = "/arena/status";

/// The name of robot `i`.
pub fn robot_name(i: usize) -> String {
    format!("robot_{i}")
}

/// The name of obstacle `o`.
pub fn person_name(o: usize) -> String {
    format!("person_{o}")
}

/// `robot_<i>` → i.
pub fn robot_index(name: &str) -> Option<usize> {
    name.strip_prefix("robot_")?.parse().ok()
}

/// The robot a per-robot topic belongs to: `robot_<i>/cmd_vel` → i.
pub fn robot_of_topic(topic: &str) -> Option<usize> {
    topic
        .trim_start_matches('/')
        .split('/')
        .next()
        .and_then(robot_index)
}

/// `person_<o>` → o.
pub fn person_index(name: &str) -> Option<usize> {
    name.strip_prefix("person_")?.parse().ok()
}

/// The body name in a motion-capture topic (`mocap/<body>/pose`).
pub fn mocap_body(topic: &str) -> Option<&str> {
    let rest = topic.trim_start_matches('/').strip_prefix("mocap/")?;
    rest.strip_suffix("/pose")
}
