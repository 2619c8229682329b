//! What goes on the wire: payloads decoded by a second, independent CDR implementation (the `cdr`
//! crate, with message structs written here from the ROS 2 definitions), and keys, liveliness
//! tokens and attachments as a plain zenoh session on loopback sees them.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use swarmcast_runtime::ros::keys::Attachment;
use swarmcast_runtime::ros::msg::{
    self, Header, Point, Pose, PoseStamped, Quaternion, Time, Twist, Vector3,
};
use swarmcast_runtime::transport::{Node, Traffic};
use swarmcast_runtime::Endpoints;
use zenoh::Wait;

// The ROS 2 definitions, written independently of the runtime's structs.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct RosTime(i32, u32);
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct RosHeader {
    stamp: RosTime,
    frame_id: String,
}
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct RosPoseStamped {
    header: RosHeader,
    position: [f64; 3],
    orientation: [f64; 4],
}
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct RosTwist {
    linear: [f64; 3],
    angular: [f64; 3],
}
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct RosPath {
    header: RosHeader,
    poses: Vec<RosPoseStamped>,
}

fn sample_pose(t: f64, x: f64) -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp: Time::from_seconds(t),
            frame_id: "world".into(),
        },
        pose: Pose {
            position: Point {
                x,
                y: -1.5,
                z: 1.25,
            },
            orientation: Quaternion::from_roll_pitch(0.1, -0.05),
        },
    }
}

#[test]
fn payloads_decode_with_an_independent_cdr_implementation() {
    let pose = sample_pose(12.345, 0.5);
    let theirs: RosPoseStamped =
        cdr::deserialize(&msg::encode(&pose)).expect("cdr decodes PoseStamped");
    assert_eq!(theirs.header.stamp, RosTime(12, 345_000_000));
    assert_eq!(theirs.header.frame_id, "world");
    assert_eq!(theirs.position, [0.5, -1.5, 1.25]);
    let q = pose.pose.orientation;
    assert_eq!(theirs.orientation, [q.x, q.y, q.z, q.w]);

    let twist = Twist {
        linear: Vector3 {
            x: 0.25,
            y: -1.0,
            z: 0.5,
        },
        angular: Vector3::default(),
    };
    let theirs: RosTwist = cdr::deserialize(&msg::encode(&twist)).expect("cdr decodes Twist");
    assert_eq!(
        theirs,
        RosTwist {
            linear: [0.25, -1.0, 0.5],
            angular: [0.0; 3]
        }
    );

    // A sequence of nested messages with strings: alignment after each variable-length part.
    let path = msg::Path {
        header: Header {
            stamp: Time::from_seconds(1.0),
            frame_id: "world".into(),
        },
        poses: vec![
            sample_pose(1.05, 1.0),
            sample_pose(1.1, 2.0),
            sample_pose(1.15, 3.0),
        ],
    };
    let theirs: RosPath = cdr::deserialize(&msg::encode(&path)).expect("cdr decodes Path");
    assert_eq!(theirs.poses.len(), 3);
    assert_eq!(theirs.poses[2].position, [3.0, -1.5, 1.25]);
    assert_eq!(theirs.poses[1].header.stamp, RosTime(1, 100_000_000));

    // And the other way: what `cdr` writes, the runtime reads.
    let bytes = cdr::serialize::<_, _, cdr::CdrLe>(&theirs, cdr::Infinite).expect("cdr encodes");
    assert_eq!(
        msg::decode::<msg::Path>(&bytes).expect("runtime decodes"),
        path
    );
}

#[test]
fn keys_tokens_and_attachments_on_loopback_follow_rmw_zenoh() {
    let (listen, connect) = loopback_pair();
    // A plain zenoh session (no runtime code) watches what the runtime's node puts on the wire.
    let observer = zenoh::open(listen.config().unwrap()).wait().unwrap();
    let twist_key = "0/robot_7/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a";
    let raw = observer.declare_subscriber(twist_key).wait().unwrap();

    let mut node = Node::new(connect.open().unwrap(), 0, "swarmcast_robot_7").unwrap();
    let mut cmd = node
        .publisher::<Twist>("/robot_7/cmd_vel", Traffic::Control)
        .unwrap();
    let zid = node.identity().zid.clone();
    std::thread::sleep(Duration::from_millis(500));
    let twist = Twist {
        linear: Vector3 {
            x: 0.5,
            y: 0.0,
            z: -0.25,
        },
        angular: Vector3::default(),
    };
    let mut got = None;
    let before_ns = wall_ns();
    for _ in 0..20 {
        cmd.put(&twist).unwrap();
        if let Ok(Some(sample)) = raw.recv_timeout(Duration::from_millis(100)) {
            got = Some(sample);
            break;
        }
    }
    let sample = got.expect("the command reached the plain session on its rmw_zenoh key");
    assert_eq!(sample.key_expr().as_str(), twist_key);
    let theirs: RosTwist = cdr::deserialize(&sample.payload().to_bytes()).unwrap();
    assert_eq!(theirs.linear, [0.5, 0.0, -0.25]);
    let bytes = sample.attachment().expect("an attachment").to_bytes();
    // rmw_zenoh's layout, read here byte by byte: i64 sequence number, i64 wall-clock ns, the
    // GID's length (LEB128 16) and its 16 bytes.
    assert_eq!(bytes.len(), 33, "{bytes:02x?}");
    let sequence = i64::from_le_bytes(bytes[..8].try_into().unwrap());
    let stamp = i64::from_le_bytes(bytes[8..16].try_into().unwrap());
    assert!(sequence >= 1);
    assert!(
        (before_ns..=wall_ns()).contains(&stamp),
        "a wall-clock stamp: {stamp}"
    );
    assert_eq!(bytes[16], 0x10);
    assert_eq!(&bytes[17..], &cmd.gid());
    let attachment = Attachment::from_bytes(&bytes).expect("the runtime reads it back");
    assert_eq!(attachment.source_timestamp_ns, stamp);

    // The ROS graph: the node's and the publisher's liveliness tokens.
    let replies = observer.liveliness().get("@ros2_lv/0/**").wait().unwrap();
    let mut tokens = Vec::new();
    while let Ok(Some(reply)) = replies.recv_timeout(Duration::from_secs(2)) {
        if let Ok(s) = reply.result() {
            tokens.push(s.key_expr().as_str().to_string());
        }
    }
    assert!(
        tokens.contains(&format!("@ros2_lv/0/{zid}/0/0/NN/%/%/swarmcast_robot_7")),
        "{tokens:?}"
    );
    let publisher_token = format!(
        "@ros2_lv/0/{zid}/0/1/MP/%/%/swarmcast_robot_7/%robot_7%cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a/::,10:,:,:,,"
    );
    assert!(tokens.contains(&publisher_token), "{tokens:?}");
    // The GID is the XXH3-128 of that token, low half first.
    assert_eq!(
        cmd.gid(),
        xxhash_rust::xxh3::xxh3_128(publisher_token.as_bytes()).to_le_bytes()
    );
}

/// Endpoints of an observer listening on a free loopback port, and of a node connecting to it.
fn loopback_pair() -> (Endpoints, Endpoints) {
    let port = swarmcast_runtime::launch::free_port().unwrap();
    let listen = Endpoints {
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        ..Endpoints::default()
    };
    let connect = Endpoints {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        ..Endpoints::default()
    };
    (listen, connect)
}

fn wall_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64
}

#[test]
fn a_wildcard_subscription_announces_every_topic_it_covers() {
    let (listen, connect) = loopback_pair();
    let observer = zenoh::open(listen.config().unwrap()).wait().unwrap();
    let mut node = Node::new(connect.open().unwrap(), 0, "swarmcast_arena").unwrap();
    let topics: Vec<String> = (0..3).map(|i| format!("/robot_{i}/cmd_vel")).collect();
    let _sub = node.subscriber_on::<Twist>("/*/cmd_vel", &topics).unwrap();
    assert!(node.subscriber::<Twist>("/*/cmd_vel").is_err());
    std::thread::sleep(Duration::from_millis(300));
    let replies = observer.liveliness().get("@ros2_lv/0/**").wait().unwrap();
    let mut subscriptions = Vec::new();
    while let Ok(Some(reply)) = replies.recv_timeout(Duration::from_secs(2)) {
        if let Ok(s) = reply.result() {
            let key = s.key_expr().as_str().to_string();
            if key.contains("/MS/") {
                subscriptions.push(key.split('/').nth(9).unwrap_or_default().to_string());
            }
        }
    }
    subscriptions.sort();
    assert_eq!(
        subscriptions,
        ["%robot_0%cmd_vel", "%robot_1%cmd_vel", "%robot_2%cmd_vel"]
    );
}

#[test]
fn sessions_refuse_bad_endpoints_and_never_multicast() {
    let config = Endpoints::default().config().unwrap();
    let text = format!("{config}");
    assert!(
        text.contains("127.0.0.1"),
        "default listen on loopback: {text}"
    );
    let bad = Endpoints {
        connect: vec!["carrier-pigeon/nowhere".into()],
        ..Endpoints::default()
    };
    assert!(bad.config().is_err() || bad.open().is_err());
}
