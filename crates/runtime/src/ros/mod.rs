//! ROS 2 over zenoh as `rmw_zenoh` lays it out: messages ([`msg`]), type hashes ([`hash`]),
//! key expressions, liveliness tokens and sample attachments ([`keys`]).

pub mod definition;
pub mod hash;
pub mod keys;
pub mod msg;
