//! The error type of the MCAP recorder.

use std::path::PathBuf;

/// A recording that could not be created, written or finished.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file system refused (create, write, rename).
    #[error("{action} {path}: {source}")]
    Io {
        /// What was attempted, e.g. `creating` or `renaming to`.
        action: &'static str,
        /// The path involved.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The requested output path exists and is not a regular file (a directory, FIFO, device
    /// or socket; after following symbolic links): the recorder never writes or renames onto it.
    #[error("{path} is a {kind}, not a regular file: give a file name for the run log")]
    NotAFile {
        /// The path as requested.
        path: PathBuf,
        /// What it is (`directory`, `FIFO`, `character device`, …), of the link's target if it
        /// is a symbolic link.
        kind: &'static str,
    },
    /// The log could not be completed (a write failed, e.g. the disk is full). The unfinished
    /// file is never left under the requested name: it was completed under the partial name
    /// (`kept`) if that still worked, else removed.
    #[error("run log {path} is incomplete ({}): {source}", match kept { Some(p) => format!("the part written is in {}", p.display()), None => "the unfinished file was removed".to_string() })]
    Incomplete {
        /// The path as requested.
        path: PathBuf,
        /// The readable partial file, if one could be completed.
        kept: Option<PathBuf>,
        /// The failure.
        #[source]
        source: Box<RecordError>,
    },
    /// The MCAP writer failed (usually an I/O error underneath).
    #[error("writing MCAP {path}: {}", mcap_detail(source))]
    Mcap {
        /// The temporary file being written.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
    /// A string that must hold JSON (scenario, schema) does not parse.
    #[error("{field} is not valid JSON: {source}")]
    InvalidJson {
        /// `scenario_json` or `schema_json` of a topic.
        field: String,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A message that cannot be serialised to JSON.
    #[error("serialising a message on {topic}: {source}")]
    Serialize {
        /// Topic of the message.
        topic: String,
        /// The serialiser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A topic registered twice.
    #[error("topic {topic} is already registered: each signal group has one channel")]
    DuplicateTopic {
        /// The topic.
        topic: String,
    },
    /// A topic name that MCAP viewers cannot address.
    #[error("topic {topic:?} is invalid: expected a non-empty name starting with '/'")]
    InvalidTopic {
        /// The topic.
        topic: String,
    },
    /// A message time that cannot be a log time (negative, non-finite or beyond u64 ns).
    #[error("time_s = {time_s} on {topic} is out of range: expected finite, >= 0 and < 1.8e10 s")]
    InvalidTime {
        /// Topic of the message.
        topic: String,
        /// The time given \[s\].
        time_s: f64,
    },
    /// A channel id that this recorder did not hand out.
    #[error("channel id {id} is unknown to this recorder")]
    UnknownChannel {
        /// The id given.
        id: u16,
    },
}

/// The writer's error with the operating-system cause spelled out (the mcap crate's I/O
/// variant does not print it, and "no space left on device" is what the user must see).
fn mcap_detail(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => format!("{e}: {io}"),
        other => other.to_string(),
    }
}
