//! The crate's error type.
//!
//! One enum, [`LogError`], for every fallible operation of the MCAP / ROS 2 layer. Each variant
//! names what it was working on (file path, topic, message type, field) and the problem, so a
//! message such as `out.mcap: topic /cue: graspcue_msgs/msg/Cue: field d_e_m at byte 212: ...`
//! can be shown to a user as it is.
//!
//! Damage found while *reading* a log is not an error: the robust reader returns what survived
//! plus a [`crate::mcap_read::DamageReport`]. Errors are for things that stop an operation as a
//! whole (cannot open the file, cannot write, wrong message type for a topic).

use std::path::PathBuf;

use crate::cdr::CdrError;

/// Every error of the MCAP / ROS 2 layer of `graspcue-log`.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// An I/O operation on a file failed.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done (`create`, `read`, `write`, `flush`, ...).
        action: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An I/O operation on a stream that has no path (an output `Write`, an input `Read`).
    #[error("{action}: {source}")]
    Stream {
        /// What was being done.
        action: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The `mcap` crate's writer reported an error.
    #[error("{path}: MCAP writer: {action}: {source}")]
    Mcap {
        /// The file being written.
        path: PathBuf,
        /// What was being done (`write message on /cue`, `finish`, ...).
        action: String,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// A CDR payload could not be decoded (or, rarely, encoded).
    #[error("{type_name}{}: {source}", topic.as_ref().map(|t| format!(" on topic {t}")).unwrap_or_default())]
    Cdr {
        /// The ROS 2 type name, e.g. `graspcue_msgs/msg/Cue`.
        type_name: String,
        /// The topic, when known.
        topic: Option<String>,
        /// What went wrong, with the field path and byte offset.
        #[source]
        source: CdrError,
    },
    /// A message's schema name is not one this crate knows, so it cannot be decoded to a typed
    /// value (it is still returned raw).
    #[error("topic {topic}: unknown schema {schema_name:?} (encoding {schema_encoding:?}, message encoding {message_encoding:?})")]
    UnknownSchema {
        /// The topic.
        topic: String,
        /// The schema name found in the file.
        schema_name: String,
        /// The schema encoding found in the file.
        schema_encoding: String,
        /// The channel's message encoding.
        message_encoding: String,
    },
    /// A topic was used with a message type other than the one already registered for it.
    #[error("{path}: topic {topic}: already registered with type {registered}, cannot write {attempted}")]
    TopicTypeMismatch {
        /// The file being written.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The type the topic was first written with.
        registered: String,
        /// The type of the rejected message.
        attempted: String,
    },
    /// A value given to a helper is not valid (e.g. a point cloud whose positions and normals
    /// differ in number).
    #[error("{what}: {problem}")]
    InvalidInput {
        /// What was being built or checked, e.g. `sensor_msgs/msg/PointCloud2 field normal_x`.
        what: String,
        /// The problem.
        problem: String,
    },
    /// A log changed between the reader's scan of it and a later read of the same bytes (a
    /// chunk no longer decompresses to what it held, or the file got shorter).
    #[error("{path}: the file changed while it was being read ({problem} at offset {offset})")]
    ChangedWhileReading {
        /// The file (`<memory>` or `<stream>` when it has no path).
        path: PathBuf,
        /// Where.
        offset: u64,
        /// What differs.
        problem: String,
    },
    /// The writer was used after it was finished or after an earlier error left it unusable.
    #[error("{path}: the writer is {state}")]
    WriterClosed {
        /// The file being written.
        path: PathBuf,
        /// `finished` or `failed`.
        state: &'static str,
    },
}

/// `Result` with [`LogError`].
pub type Result<T, E = LogError> = std::result::Result<T, E>;

impl LogError {
    /// An I/O error on `path` while doing `action`.
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        LogError::Io {
            path: path.into(),
            action,
            source,
        }
    }
}
