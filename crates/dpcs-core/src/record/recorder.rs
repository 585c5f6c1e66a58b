//! The MCAP recorder: one file per run, a channel per signal group, finished on drop.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use mcap::records::{MessageHeader, Metadata};
use serde::Serialize;

use super::error::RecordError;
use super::messages::{
    CatenaryUplift, ContactForce, Control, Estimate, Measurement, PantographState, RecordMessage,
    RunMetrics, METRICS_TOPIC, UPLIFT_TOPIC,
};

/// Name of the metadata record holding the scenario JSON (key `json`).
pub const SCENARIO_METADATA: &str = "dpcs.scenario";
/// Name of the metadata record holding how the run ended (keys `status`, and `reason` if aborted).
pub const STATUS_METADATA: &str = "dpcs.status";

/// Largest log time: u64 nanoseconds, with margin [s].
const MAX_TIME_S: f64 = 1.8e10;

/// Distinguishes temporary names of recorders created by one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writer settings; the defaults suit a simulator recording at about 1 kHz.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderOptions {
    /// Target uncompressed chunk size \[bytes\]; default 1 MiB; > 0. A chunk is the unit that is
    /// compressed and the granularity a crashed run can lose at most.
    pub chunk_size_bytes: u64,
    /// zstd level; default 1; 0 means zstd's own default (3); up to 22 trades speed for size.
    /// Level 1 is the default because on the simulator's JSON it was measured no slower and
    /// smaller than level 3 (benches/record.rs: 576 vs 614 bytes per double-pantograph step).
    pub zstd_level: u32,
    /// zstd worker threads; default 0 (compress on the caller's thread, so a recorder never
    /// competes with the simulator for cores it was not given).
    pub compression_threads: u32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            chunk_size_bytes: 1 << 20,
            zstd_level: 1,
            compression_threads: 0,
        }
    }
}

/// Handle to a channel of one [`Recorder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(usize);

/// The five channels of one pantograph, registered by [`Recorder::pantograph_channels`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PantographChannels {
    /// `<prefix>/contact_force` ([`ContactForce`]).
    pub contact_force: ChannelId,
    /// `<prefix>/state` ([`PantographState`], the true state).
    pub state: ChannelId,
    /// `<prefix>/estimate` ([`Estimate`]).
    pub estimate: ChannelId,
    /// `<prefix>/measurement` ([`Measurement`], with the arrival flag).
    pub measurement: ChannelId,
    /// `<prefix>/control` ([`Control`]: command, applied, delay).
    pub control: ChannelId,
}

#[derive(Debug)]
struct Channel {
    mcap_id: u16,
    topic: String,
    sequence: u32,
    messages: u64,
}

/// An MCAP run log written under a temporary name and renamed when the run ends.
///
/// **Naming rule.** While recording, the file is `.<name>.<pid>-<n>.tmp` in the requested
/// directory. [`finish`](Self::finish) completes it and renames it to the requested name, so a
/// file with the requested name exists only for a run that finished. A run that ends any other
/// way — [`abort`](Self::abort) on an error, or the recorder dropped (early return, panic) — is
/// still completed into a readable MCAP (all messages up to that point, summary, `dpcs.status`
/// metadata with `status = aborted` and the reason) and renamed to the *partial* name:
/// `run.mcap` → `run.partial.mcap` (a name without `.mcap` gets `.partial.mcap` appended). A
/// previous file of the same name is replaced atomically by the rename.
///
/// **Targets.** A requested path that exists and is not a regular file (directory, FIFO,
/// device, socket) is refused at [`create`](Self::create) ([`RecordError::NotAFile`]): nothing
/// is opened or renamed onto it. A symbolic link is followed: the temporary file is made next to
/// the link's target and renamed onto it, so the link stays and points at the finished log; the
/// partial name is formed from the target's name. If the file cannot be completed (a write
/// fails, e.g. on a full disk) it is removed and the error is [`RecordError::Incomplete`]: the
/// requested and the partial name only ever hold readable MCAP files.
///
/// Messages are JSON with a JSON schema per channel, in zstd-compressed chunks; log and publish
/// time are the simulated time in nanoseconds.
pub struct Recorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: Vec<Channel>,
    temp_path: PathBuf,
    final_path: PathBuf,
    /// `final_path` with symbolic links followed: what the finished file is renamed onto.
    target_path: PathBuf,
    partial_path: PathBuf,
    last_log_time: u64,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("temp_path", &self.temp_path)
            .field("final_path", &self.final_path)
            .field("channels", &self.channels)
            .field("open", &self.writer.is_some())
            .finish_non_exhaustive()
    }
}

/// Symbolic links followed before giving up (the limit Linux applies, `MAXSYMLINKS`).
const MAX_LINKS: usize = 40;

/// What a non-regular file is, for [`RecordError::NotAFile`].
fn file_kind(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_char_device() {
            return "character device";
        }
        if t.is_block_device() {
            return "block device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    if t.is_dir() {
        "directory"
    } else {
        "non-regular file"
    }
}

/// The file `path` names once symbolic links are followed (a dangling link names its missing
/// target), checked to be a regular file or absent. Renaming onto this target writes through
/// the link and keeps it.
fn resolve_target(path: &Path) -> Result<PathBuf, RecordError> {
    let mut p = path.to_path_buf();
    for _ in 0..=MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p).map_err(|source| RecordError::Io {
                    action: "reading the symbolic link",
                    path: p.clone(),
                    source,
                })?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            Ok(m) if m.is_file() => return Ok(p),
            Ok(m) => {
                return Err(RecordError::NotAFile {
                    path: path.to_path_buf(),
                    kind: file_kind(m.file_type()),
                })
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(p),
            Err(source) => {
                return Err(RecordError::Io {
                    action: "inspecting",
                    path: p,
                    source,
                })
            }
        }
    }
    Err(RecordError::Io {
        action: "resolving",
        path: path.to_path_buf(),
        source: std::io::Error::other(format!("more than {MAX_LINKS} symbolic links")),
    })
}

/// `run.mcap` → `run.partial.mcap`; `run` → `run.partial.mcap`.
fn partial_name(final_path: &Path) -> PathBuf {
    let name = final_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".mcap").unwrap_or(&name);
    final_path.with_file_name(format!("{stem}.partial.mcap"))
}

impl Recorder {
    /// Starts a recording that will be named `path` when finished, with the scenario JSON stored
    /// as the `dpcs.scenario` metadata record; default [`RecorderOptions`].
    ///
    /// Errors: `scenario_json` not valid JSON; `path` without a file name; `path` (or its
    /// partial name) an existing non-regular file ([`RecordError::NotAFile`]); the directory
    /// not writable ([`RecordError::Io`] naming the path).
    pub fn create(path: impl AsRef<Path>, scenario_json: &str) -> Result<Self, RecordError> {
        Self::create_with_options(path, scenario_json, RecorderOptions::default())
    }

    /// [`create`](Self::create) with explicit writer settings.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        scenario_json: &str,
        options: RecorderOptions,
    ) -> Result<Self, RecordError> {
        let final_path = path.as_ref().to_path_buf();
        serde_json::from_str::<serde_json::Value>(scenario_json).map_err(|source| {
            RecordError::InvalidJson {
                field: "scenario_json".into(),
                source,
            }
        })?;
        let Some(name) = final_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
        else {
            return Err(RecordError::Io {
                action: "creating",
                path: final_path,
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "the path has no file name",
                ),
            });
        };
        let target_path = resolve_target(&final_path)?;
        let partial_path = resolve_target(&partial_name(&target_path))?;
        let name = target_path
            .file_name()
            .map_or(name, |n| n.to_string_lossy().into_owned());
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_path =
            target_path.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id()));
        let file = File::create_new(&temp_path).map_err(|source| RecordError::Io {
            action: "creating a temporary file next to",
            path: target_path.clone(),
            source,
        })?;
        let mcap_err = |source| RecordError::Mcap {
            path: temp_path.clone(),
            source,
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            .compression_threads(options.compression_threads)
            .chunk_size(Some(options.chunk_size_bytes.max(1)))
            .profile("")
            .library(concat!("dpcs ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let scenario = Metadata {
            name: SCENARIO_METADATA.into(),
            metadata: BTreeMap::from([("json".to_string(), scenario_json.to_string())]),
        };
        writer.write_metadata(&scenario).map_err(mcap_err)?;
        Ok(Self {
            writer: Some(writer),
            channels: Vec::new(),
            temp_path,
            final_path,
            target_path,
            partial_path,
            last_log_time: 0,
            buf: Vec::with_capacity(512),
        })
    }

    /// The name the file gets on [`finish`](Self::finish), as requested.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// [`final_path`](Self::final_path) with symbolic links followed: the file the finished log
    /// is renamed onto (the link itself stays).
    pub fn target_path(&self) -> &Path {
        &self.target_path
    }

    /// The name the file gets on [`abort`](Self::abort) or drop.
    pub fn partial_path(&self) -> &Path {
        &self.partial_path
    }

    /// The temporary name written to while recording.
    pub fn temp_path(&self) -> &Path {
        &self.temp_path
    }

    /// Registers `topic` with a JSON schema (`schema_json`, shown under `schema_name`); JSON
    /// message encoding.
    ///
    /// Errors: `topic` empty or not starting with `/`; registered before; `schema_json` not JSON.
    pub fn channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_json: &str,
    ) -> Result<ChannelId, RecordError> {
        if !topic.starts_with('/') || topic.len() < 2 {
            return Err(RecordError::InvalidTopic {
                topic: topic.into(),
            });
        }
        if self.channels.iter().any(|c| c.topic == topic) {
            return Err(RecordError::DuplicateTopic {
                topic: topic.into(),
            });
        }
        serde_json::from_str::<serde_json::Value>(schema_json).map_err(|source| {
            RecordError::InvalidJson {
                field: format!("schema_json of {topic}"),
                source,
            }
        })?;
        let (writer, temp_path) = self.writer_mut();
        let mcap_err = |source| RecordError::Mcap {
            path: temp_path.to_path_buf(),
            source,
        };
        let schema_id = writer
            .add_schema(schema_name, "jsonschema", schema_json.as_bytes())
            .map_err(mcap_err)?;
        let mcap_id = writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(mcap_err)?;
        self.channels.push(Channel {
            mcap_id,
            topic: topic.into(),
            sequence: 0,
            messages: 0,
        });
        Ok(ChannelId(self.channels.len() - 1))
    }

    /// Registers `topic` for messages of type `T` with `T`'s schema.
    pub fn channel_for<T: RecordMessage>(&mut self, topic: &str) -> Result<ChannelId, RecordError> {
        let schema = T::json_schema().to_string();
        self.channel(topic, T::SCHEMA_NAME, &schema)
    }

    /// Registers the five channels of one pantograph under `prefix` (e.g. `/lp`, `/tp`).
    pub fn pantograph_channels(&mut self, prefix: &str) -> Result<PantographChannels, RecordError> {
        Ok(PantographChannels {
            contact_force: self.channel_for::<ContactForce>(&format!("{prefix}/contact_force"))?,
            state: self.channel_for::<PantographState>(&format!("{prefix}/state"))?,
            estimate: self.channel_for::<Estimate>(&format!("{prefix}/estimate"))?,
            measurement: self.channel_for::<Measurement>(&format!("{prefix}/measurement"))?,
            control: self.channel_for::<Control>(&format!("{prefix}/control"))?,
        })
    }

    /// Registers `/catenary/uplift` ([`CatenaryUplift`]).
    pub fn uplift_channel(&mut self) -> Result<ChannelId, RecordError> {
        self.channel_for::<CatenaryUplift>(UPLIFT_TOPIC)
    }

    /// Writes `message` as JSON on `channel` at simulated time `time_s` (log time in ns).
    ///
    /// Errors: unknown channel; `time_s` negative, non-finite or ≥ 1.8e10 s; a message that does
    /// not serialise; the file system.
    pub fn write(
        &mut self,
        channel: ChannelId,
        time_s: f64,
        message: &impl Serialize,
    ) -> Result<(), RecordError> {
        let Some(ch) = self.channels.get_mut(channel.0) else {
            return Err(RecordError::UnknownChannel {
                id: channel.0 as u16,
            });
        };
        if !(time_s.is_finite() && (0.0..MAX_TIME_S).contains(&time_s)) {
            return Err(RecordError::InvalidTime {
                topic: ch.topic.clone(),
                time_s,
            });
        }
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, message).map_err(|source| RecordError::Serialize {
            topic: ch.topic.clone(),
            source,
        })?;
        let log_time = (time_s * 1e9).round() as u64;
        let header = MessageHeader {
            channel_id: ch.mcap_id,
            sequence: ch.sequence,
            log_time,
            publish_time: log_time,
        };
        ch.sequence = ch.sequence.wrapping_add(1);
        ch.messages += 1;
        self.last_log_time = self.last_log_time.max(log_time);
        // Invariant: `writer` is only taken by `complete`, reached through `finish(self)`,
        // `abort(self)` or drop, so a live `&mut self` always has it.
        let writer = self.writer.as_mut().expect("writer present until finish");
        writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| RecordError::Mcap {
                path: self.temp_path.clone(),
                source,
            })
    }

    /// Writes the end-of-run metrics on `/run/metrics` at simulated time `time_s`.
    pub fn write_run_metrics(
        &mut self,
        time_s: f64,
        metrics: &RunMetrics,
    ) -> Result<(), RecordError> {
        let id = match self.channels.iter().position(|c| c.topic == METRICS_TOPIC) {
            Some(i) => ChannelId(i),
            None => self.channel_for::<RunMetrics>(METRICS_TOPIC)?,
        };
        self.write(id, time_s, metrics)
    }

    /// Messages written so far on `channel` (0 for an unknown id).
    pub fn message_count(&self, channel: ChannelId) -> u64 {
        self.channels.get(channel.0).map_or(0, |c| c.messages)
    }

    /// Completes the file and renames it onto [`target_path`](Self::target_path) (through a
    /// symbolic link); returns [`final_path`](Self::final_path).
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        let status = BTreeMap::from([("status".to_string(), "finished".to_string())]);
        let target = self.target_path.clone();
        self.complete(status, target)?;
        Ok(self.final_path.clone())
    }

    /// Completes the file as an aborted run (the `dpcs.status` metadata holds `reason`) and
    /// renames it to [`partial_path`](Self::partial_path), which it returns.
    pub fn abort(mut self, reason: &str) -> Result<PathBuf, RecordError> {
        self.abort_in_place(reason)
    }

    fn abort_in_place(&mut self, reason: &str) -> Result<PathBuf, RecordError> {
        let status = BTreeMap::from([
            ("status".to_string(), "aborted".to_string()),
            ("reason".to_string(), reason.to_string()),
        ]);
        let target = self.partial_path.clone();
        self.complete(status, target)
    }

    fn writer_mut(&mut self) -> (&mut mcap::Writer<BufWriter<File>>, &Path) {
        (
            self.writer.as_mut().expect("writer present until finish"),
            &self.temp_path,
        )
    }

    /// Status record, summary and footer, flush and sync, then rename to `target`. On a writer
    /// failure (a full disk) the file cannot be completed into a readable MCAP: it is removed,
    /// never left under the temporary name nor given the final or the partial name, and the
    /// error is [`RecordError::Incomplete`].
    fn complete(
        &mut self,
        status: BTreeMap<String, String>,
        target: PathBuf,
    ) -> Result<PathBuf, RecordError> {
        let Some(mut writer) = self.writer.take() else {
            return Ok(target);
        };
        let temp = self.temp_path.clone();
        let mcap_err = |source| RecordError::Mcap {
            path: temp.clone(),
            source,
        };
        let written = writer
            .write_metadata(&Metadata {
                name: STATUS_METADATA.into(),
                metadata: status,
            })
            .and_then(|()| writer.finish().map(|_| ()))
            .map_err(mcap_err)
            .and_then(|()| {
                let mut buffered = writer.into_inner();
                buffered
                    .flush()
                    .and_then(|()| buffered.get_ref().sync_all())
                    .map_err(|source| RecordError::Io {
                        action: "flushing",
                        path: temp.clone(),
                        source,
                    })
            });
        if let Err(e) = written {
            let _ = std::fs::remove_file(&temp);
            return Err(RecordError::Incomplete {
                path: self.final_path.clone(),
                kept: None,
                source: Box::new(e),
            });
        }
        std::fs::rename(&temp, &target).map_err(|source| RecordError::Io {
            action: "renaming to",
            path: target.clone(),
            source,
        })?;
        Ok(target)
    }
}

impl Drop for Recorder {
    /// An unfinished recorder completes its file under the partial name (errors are ignored:
    /// there is no one to report them to).
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.abort_in_place("recorder dropped before finish (early return or panic)");
        }
    }
}
