//! rosbag2 bags as ROS 2 Jazzy's `ros2 bag record -s mcap` writes them: a folder with
//! `metadata.yaml` (format version 9) and one MCAP file (profile `ros2`), whose schemas are
//! `ros2msg` definitions and whose messages are the CDR payloads as they went over the wire,
//! each channel carrying its QoS (`offered_qos_profiles`) and type hash (`topic_type_hash`).
//! The MCAP file is written under a temporary name and renamed when complete, after which
//! `metadata.yaml` is written: an interrupted recording leaves no bag that looks finished.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::ros::definition::ros2msg;
use crate::ros::hash::type_hash;
use crate::ros::msg::{self, Message};

/// Why a bag could not be written.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The folder or a file in it.
    #[error("{path}: {reason}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The MCAP writer refused.
    #[error("{path}: MCAP: {reason}")]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A type the runtime has no definition of.
    #[error("no message definition of {0}")]
    UnknownType(String),
}

/// ROS 2's default QoS profile (reliable, volatile, keep-last 10; the durations infinite) as
/// rosbag2 version 9 writes it, the profile every swarmcast endpoint offers.
const DEFAULT_QOS_YAML: &str = "- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";

struct Channel {
    id: u16,
    type_name: String,
    count: u64,
}

/// What a finished bag holds.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BagSummary {
    /// Messages written.
    pub messages: u64,
    /// Topics with at least one message.
    pub topics: usize,
}

/// A rosbag2 bag being written.
pub struct BagWriter {
    dir: PathBuf,
    partial: PathBuf,
    file_name: String,
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<String, u16>,
    channels: BTreeMap<String, Channel>,
    first_ns: u64,
    last_ns: u64,
    messages: u64,
}

fn io(path: &Path, e: impl std::fmt::Display) -> BagError {
    BagError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Checks that `dir` can take a new bag: it does not exist, or it is an empty folder.
pub fn check_new_folder(dir: &Path) -> Result<(), BagError> {
    if dir.exists() {
        let mut entries = std::fs::read_dir(dir).map_err(|e| io(dir, e))?;
        if entries.next().is_some() {
            return Err(io(
                dir,
                "exists and is not empty; a bag needs a folder of its own",
            ));
        }
    }
    Ok(())
}

impl BagWriter {
    /// Starts a bag in folder `dir`, which must not exist or be empty (as `ros2 bag record -o`).
    pub fn create(dir: &Path) -> Result<Self, BagError> {
        check_new_folder(dir)?;
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let name = dir
            .file_name()
            .map_or_else(|| "bag".to_string(), |n| n.to_string_lossy().into_owned());
        let file_name = format!("{name}_0.mcap");
        let partial = dir.join(format!(".{file_name}.partial"));
        let file = File::create(&partial).map_err(|e| io(&partial, e))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("swarmcast ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .create(BufWriter::new(file))
            .map_err(|e| BagError::Mcap {
                path: partial.clone(),
                reason: e.to_string(),
            })?;
        Ok(Self {
            dir: dir.to_path_buf(),
            partial,
            file_name,
            writer,
            schemas: HashMap::new(),
            channels: BTreeMap::new(),
            first_ns: u64::MAX,
            last_ns: 0,
            messages: 0,
        })
    }

    fn mcap_error(&self, e: impl std::fmt::Display) -> BagError {
        BagError::Mcap {
            path: self.partial.clone(),
            reason: e.to_string(),
        }
    }

    fn channel(&mut self, topic: &str, type_name: &str) -> Result<u16, BagError> {
        if let Some(c) = self.channels.get(topic) {
            if c.type_name == type_name {
                return Ok(c.id);
            }
        }
        let schema = match self.schemas.get(type_name) {
            Some(id) => *id,
            None => {
                let text =
                    ros2msg(type_name).ok_or_else(|| BagError::UnknownType(type_name.into()))?;
                let id = self
                    .writer
                    .add_schema(type_name, "ros2msg", text.as_bytes())
                    .map_err(|e| self.mcap_error(e))?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let metadata = BTreeMap::from([
            (
                "offered_qos_profiles".to_string(),
                DEFAULT_QOS_YAML.to_string(),
            ),
            ("topic_type_hash".to_string(), type_hash(type_name)),
        ]);
        let id = self
            .writer
            .add_channel(schema, topic, "cdr", &metadata)
            .map_err(|e| self.mcap_error(e))?;
        // One type per topic in a bag: a second type on a topic keeps the first's entry.
        self.channels.entry(topic.to_string()).or_insert(Channel {
            id,
            type_name: type_name.to_string(),
            count: 0,
        });
        Ok(id)
    }

    /// Writes one CDR payload (with its encapsulation header, as on the wire) of `type_name` on
    /// `topic`, received at `log_time_ns` and published at `publish_time_ns` (ns since the Unix
    /// epoch).
    pub fn write_cdr(
        &mut self,
        topic: &str,
        type_name: &str,
        cdr: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        let channel_id = self.channel(topic, type_name)?;
        let sequence = self.channels.get_mut(topic).map_or(0, |c| {
            if c.id == channel_id {
                c.count += 1;
            }
            c.count as u32
        });
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id,
                    sequence,
                    log_time: log_time_ns,
                    publish_time: publish_time_ns,
                },
                cdr,
            )
            .map_err(|e| self.mcap_error(e))?;
        self.first_ns = self.first_ns.min(log_time_ns);
        self.last_ns = self.last_ns.max(log_time_ns);
        self.messages += 1;
        Ok(())
    }

    /// Writes `message` on `topic` (see [`Self::write_cdr`]).
    pub fn write<M: Message>(
        &mut self,
        topic: &str,
        message: &M,
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), BagError> {
        self.write_cdr(
            topic,
            M::TYPE_NAME,
            &msg::encode(message),
            log_time_ns,
            publish_time_ns,
        )
    }

    /// Completes the MCAP file, gives it its name and writes `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.writer.finish().map_err(|e| self.mcap_error(e))?;
        let path = self.dir.join(&self.file_name);
        std::fs::rename(&self.partial, &path).map_err(|e| io(&path, e))?;
        let metadata = self.dir.join("metadata.yaml");
        let tmp = self.dir.join(".metadata.yaml.partial");
        std::fs::write(&tmp, self.metadata_yaml()).map_err(|e| io(&tmp, e))?;
        std::fs::rename(&tmp, &metadata).map_err(|e| io(&metadata, e))?;
        Ok(BagSummary {
            messages: self.messages,
            topics: self.channels.len(),
        })
    }

    fn metadata_yaml(&self) -> String {
        let start = if self.messages == 0 { 0 } else { self.first_ns };
        let duration = self.last_ns.saturating_sub(start);
        let mut y = String::from("rosbag2_bagfile_information:\n  version: 9\n");
        y.push_str("  storage_identifier: mcap\n");
        y.push_str(&format!("  duration:\n    nanoseconds: {duration}\n"));
        y.push_str(&format!(
            "  starting_time:\n    nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!("  message_count: {}\n", self.messages));
        y.push_str("  topics_with_message_count:\n");
        for (topic, c) in &self.channels {
            y.push_str("    - topic_metadata:\n");
            y.push_str(&format!("        name: {topic}\n"));
            y.push_str(&format!("        type: {}\n", c.type_name));
            y.push_str("        serialization_format: cdr\n");
            y.push_str("        offered_qos_profiles:\n");
            for line in DEFAULT_QOS_YAML.lines() {
                y.push_str("          ");
                y.push_str(line);
                y.push('\n');
            }
            y.push_str(&format!(
                "        type_description_hash: {}\n",
                type_hash(&c.type_name)
            ));
            y.push_str(&format!("      message_count: {}\n", c.count));
        }
        y.push_str("  compression_format: \"\"\n  compression_mode: \"\"\n");
        y.push_str(&format!(
            "  relative_file_paths:\n    - {}\n",
            self.file_name
        ));
        y.push_str("  files:\n");
        y.push_str(&format!("    - path: {}\n", self.file_name));
        y.push_str(&format!(
            "      starting_time:\n        nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!(
            "      duration:\n        nanoseconds: {duration}\n"
        ));
        y.push_str(&format!("      message_count: {}\n", self.messages));
        y.push_str("  custom_data: ~\n  ros_distro: jazzy\n");
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msg::{RosString, Twist};

    #[test]
    fn a_bag_is_a_folder_with_metadata_and_one_mcap_file() {
        let dir = tempfile::tempdir().unwrap();
        let bag = dir.path().join("run");
        let mut w = BagWriter::create(&bag).unwrap();
        for k in 0..3u64 {
            w.write("/robot_0/cmd_vel", &Twist::default(), 1_000 + k, 900 + k)
                .unwrap();
        }
        w.write(
            "/robot_0/status",
            &RosString { data: "{}".into() },
            2_000,
            2_000,
        )
        .unwrap();
        assert!(matches!(
            w.write_cdr("/x", "geometry_msgs/msg/Wrench", &[0, 1, 0, 0], 1, 1),
            Err(BagError::UnknownType(_))
        ));
        let summary = w.finish().unwrap();
        assert_eq!(
            summary,
            BagSummary {
                messages: 4,
                topics: 2
            }
        );
        let mut names: Vec<String> = std::fs::read_dir(&bag)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["metadata.yaml", "run_0.mcap"]);
        let yaml = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
        assert!(yaml.contains("message_count: 4"), "{yaml}");
        assert!(yaml.contains("nanoseconds: 1000\n"), "{yaml}");
        let mcap = std::fs::read(bag.join("run_0.mcap")).unwrap();
        assert_eq!(&mcap[..8], b"\x89MCAP0\r\n");
        // A second bag into the same folder is refused.
        assert!(BagWriter::create(&bag).is_err());
    }
}
