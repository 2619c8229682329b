//! The robot runtime's ROS 2 decoders on bytes from the bus: CDR payloads of every message type
//! it speaks, `rmw_zenoh` attachments and key expressions. None may panic; a payload that decodes
//! must re-encode to bytes that decode to the same encoding (no lossy or ambiguous reading).
#![no_main]

use libfuzzer_sys::fuzz_target;
use swarmcast_runtime::ros::keys::{self, Attachment};
use swarmcast_runtime::ros::msg::{self, Message};
use swarmcast_runtime::{ros::hash, topics};

fn round_trip<M: Message>(payload: &[u8]) {
    if let Ok(m) = msg::decode::<M>(payload) {
        let once = msg::encode(&m);
        let again = msg::decode::<M>(&once).expect("its own encoding decodes");
        assert_eq!(msg::encode(&again), once, "{}", M::TYPE_NAME);
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&selector, payload)) = data.split_first() else {
        return;
    };
    match selector % 12 {
        0 => round_trip::<msg::PoseStamped>(payload),
        1 => round_trip::<msg::Vector3Stamped>(payload),
        2 => round_trip::<msg::Twist>(payload),
        3 => round_trip::<msg::TwistStamped>(payload),
        4 => round_trip::<msg::Path>(payload),
        5 => round_trip::<msg::RosString>(payload),
        6 => round_trip::<msg::Clock>(payload),
        7 => round_trip::<msg::MarkerArray>(payload),
        8 => round_trip::<msg::TfMessage>(payload),
        9 => {
            if let Some(a) = Attachment::from_bytes(payload) {
                assert_eq!(Attachment::from_bytes(&a.to_bytes()), Some(a));
            }
        }
        _ => {
            let text = String::from_utf8_lossy(payload);
            if let Some((topic, type_name)) = keys::parse_topic_key(&text) {
                assert_eq!(hash::ros_type_name(&hash::dds_type_name(&type_name)), Some(type_name));
                assert!(topic.starts_with('/'));
            }
            let _ = topics::robot_of_topic(&text);
            let _ = topics::mocap_body(&text);
            let _ = hash::ros_type_name(&text);
        }
    }
});
