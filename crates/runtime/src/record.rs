//! Recording the live bus as a rosbag2 bag (`arena --record DIR`, `launch --record DIR`): one
//! subscription to every key of the domain on the arena's session, samples handed to a writer
//! thread through a bounded queue (a recorder that falls behind drops and counts samples; it
//! never slows the arena), written with the wall-clock time they arrived (`log_time`) and the
//! time their publisher stamped in the attachment (`publish_time`).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use serde::Serialize;
use zenoh::{Session, Wait};

use crate::bag::{BagError, BagWriter};
use crate::ros::keys::{self, Attachment};
use crate::ros::msg;
use crate::transport::{Result, RuntimeError};

/// Samples waiting for the writer before the recorder drops new ones.
pub const RECORD_QUEUE: usize = 65_536;

struct Sample {
    topic: String,
    type_name: String,
    payload: Vec<u8>,
    log_ns: u64,
    publish_ns: u64,
}

/// What a recording holds and what it left out.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RecordReport {
    /// Messages written.
    pub messages: u64,
    /// Topics written.
    pub topics: usize,
    /// Samples of types the runtime has no definition of, or under a type hash other than the
    /// type's (another ROS distribution), not written.
    pub unknown_type: usize,
    /// Samples whose payload does not decode as their type, not written.
    pub malformed: usize,
    /// Samples dropped because the writer fell behind.
    pub overflow: usize,
}

/// A recording in progress.
pub struct Recorder {
    subscriber: Option<zenoh::pubsub::Subscriber<()>>,
    sender: Option<SyncSender<Sample>>,
    writer: Option<JoinHandle<std::result::Result<RecordReport, BagError>>>,
    overflow: Arc<AtomicUsize>,
    unknown: Arc<AtomicUsize>,
}

fn write_all(
    mut bag: BagWriter,
    samples: Receiver<Sample>,
) -> std::result::Result<RecordReport, BagError> {
    let mut report = RecordReport::default();
    for s in samples {
        if !msg::decodes(&s.type_name, &s.payload) {
            report.malformed += 1;
            continue;
        }
        bag.write_cdr(&s.topic, &s.type_name, &s.payload, s.log_ns, s.publish_ns)?;
    }
    let summary = bag.finish()?;
    report.messages = summary.messages;
    report.topics = summary.topics;
    Ok(report)
}

impl Recorder {
    /// Starts recording every topic of `domain` on `session` into a new bag in `dir`.
    pub fn start(session: &Session, domain: u32, dir: &Path) -> Result<Self> {
        let bag = BagWriter::create(dir).map_err(|e| RuntimeError::Invalid {
            field: "record folder".into(),
            reason: e.to_string(),
        })?;
        let (sender, receiver) = sync_channel::<Sample>(RECORD_QUEUE);
        let overflow = Arc::new(AtomicUsize::new(0));
        let unknown = Arc::new(AtomicUsize::new(0));
        let writer = std::thread::Builder::new()
            .name("bag writer".into())
            .spawn(move || write_all(bag, receiver))
            .map_err(|e| RuntimeError::Other(format!("cannot start the bag writer: {e}")))?;
        let (tx, lost, unknown_types) = (sender.clone(), overflow.clone(), unknown.clone());
        let subscriber = session
            .declare_subscriber(format!("{domain}/**"))
            .callback(move |sample| {
                let log_ns = keys::wall_clock_ns().max(0) as u64;
                let Some((topic, type_name)) = keys::parse_topic_key(sample.key_expr().as_str())
                else {
                    unknown_types.fetch_add(1, Ordering::Relaxed);
                    return;
                };
                let publish_ns = sample
                    .attachment()
                    .and_then(Attachment::from_zbytes)
                    .map_or(log_ns, |a| a.source_timestamp_ns.max(0) as u64);
                let s = Sample {
                    topic,
                    type_name,
                    payload: sample.payload().to_bytes().into_owned(),
                    log_ns,
                    publish_ns,
                };
                if let Err(TrySendError::Full(_)) = tx.try_send(s) {
                    lost.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(RuntimeError::zenoh)?;
        Ok(Self {
            subscriber: Some(subscriber),
            sender: Some(sender),
            writer: Some(writer),
            overflow,
            unknown,
        })
    }

    /// Stops recording, completes the bag and says what it holds.
    pub fn finish(mut self) -> Result<RecordReport> {
        self.stop()
    }

    fn stop(&mut self) -> Result<RecordReport> {
        if let Some(s) = self.subscriber.take() {
            let _ = s.undeclare().wait();
        }
        drop(self.sender.take());
        let writer = self
            .writer
            .take()
            .ok_or_else(|| RuntimeError::Other("the recording was already finished".into()))?;
        let mut report = writer
            .join()
            .map_err(|_| RuntimeError::Other("the bag writer panicked".into()))?
            .map_err(|e| RuntimeError::Other(format!("recording: {e}")))?;
        report.overflow = self.overflow.load(Ordering::Relaxed);
        report.unknown_type = self.unknown.load(Ordering::Relaxed);
        Ok(report)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // A recording dropped on an error path still gets its bag completed.
        if self.writer.is_some() {
            let _ = self.stop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_of_known_types_and_their_own_hash_are_recorded() {
        let key = keys::topic_key(0, "/robot_0/cmd_vel", "geometry_msgs/msg/Twist");
        assert_eq!(
            keys::parse_topic_key(&key),
            Some(("/robot_0/cmd_vel".into(), "geometry_msgs/msg/Twist".into()))
        );
        let humble = "0/robot_0/cmd_vel/geometry_msgs::msg::dds_::Twist_/TypeHashNotSupported";
        assert_eq!(keys::parse_topic_key(humble), None);
        let unknown =
            keys::topic_key(0, "/x", "geometry_msgs/msg/Twist").replace("Twist_", "Wrench_");
        assert_eq!(keys::parse_topic_key(&unknown), None);
        assert_eq!(keys::parse_topic_key("0/short"), None);
    }
}
