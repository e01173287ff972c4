//! [`McapLogger`]: the real-time producer side and the writer thread behind it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::pool::{open_writer, FlushPolicy, McapWriter, PooledRecord, RecordPool, WhenFull, WriteCount};
use super::sample::{LogSample, MAX_AXES};
use super::schema::{encode, time_ns, GROUPS};
use super::{LogError, LogSink};

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogCompression {
    /// Plain chunks.
    None,
    /// zstd: JSON floats shrink about threefold. Each chunk is compressed whole before
    /// it is written, so a killed process still leaves complete chunks behind.
    #[default]
    Zstd,
}

poise_settings::settings! {
    /// Settings of an [`McapLogger`]; every buffer is sized from them at `create`, and
    /// the file's layout and metadata follow them, so every field is fixed at setup.
    #[derive(Debug, Clone, PartialEq)]
    pub struct LoggerConfig => LogError {
        /// MPC horizon N: the length of each axis' predicted COP.
        [setup] pub horizon: usize = 250,
        /// The live axes' names, in sample order (1 or 2, e.g. `["x", "y"]`).
        [setup] pub axis_names: Vec<String> = vec!["x".to_owned(), "y".to_owned()],
        /// Samples in the pool: how many ticks the writer may lag before ticks are dropped.
        [setup] pub capacity: usize = 1024,
        /// Target uncompressed chunk size, bytes.
        [setup] pub chunk_size: u64 = 1 << 20,
        /// A chunk is finished and handed to the OS at least this often while data comes,
        /// bounding what a killed process loses.
        [setup] pub flush_interval: Duration = Duration::from_secs(1),
        /// Chunk compression.
        [setup] pub compression: LogCompression = LogCompression::Zstd,
        /// Free-form run description, written as the file's `poise.run` metadata.
        [setup] pub metadata: BTreeMap<String, String> = BTreeMap::new(),
        /// What recording does when the writer lags by the whole pool: drop (never
        /// block, for real-time loops) or wait (no record lost: offline runs).
        [setup] pub when_full: WhenFull = WhenFull::Drop,
    }
}

impl LoggerConfig {
    /// The default settings for horizon `horizon`.
    pub fn new(horizon: usize) -> Self {
        Self {
            horizon,
            ..Self::default()
        }
    }

    /// Checks the settings.
    /// The most memory the record pool may take, bytes (1 GiB).
    pub const MAX_POOL_BYTES: f64 = (1u64 << 30) as f64;

    pub fn validate(&self) -> Result<(), LogError> {
        let bad = |msg: String| Err(LogError::Config(msg));
        if self.axis_names.is_empty() || self.axis_names.len() > MAX_AXES {
            return bad(format!(
                "axis_names must hold 1 to {MAX_AXES} names, got {}",
                self.axis_names.len()
            ));
        }
        if self.axis_names.iter().any(|n| n.is_empty() || n == "t") {
            return bad("axis names must be non-empty and not `t`".to_owned());
        }
        if self.axis_names.len() == 2 && self.axis_names[0] == self.axis_names[1] {
            return bad("axis names must differ".to_owned());
        }
        if self.capacity == 0 {
            return bad("capacity must be >= 1".to_owned());
        }
        // The pool holds `capacity` records of `horizon` predicted COPs per axis.
        let bytes = self.capacity as f64 * self.horizon as f64 * self.axis_names.len() as f64 * 8.0;
        if bytes > Self::MAX_POOL_BYTES {
            return bad(format!(
                "a pool of {} records with a horizon of {} would take {:.1} GB, more than {:.1} GB: lower capacity or horizon",
                self.capacity,
                self.horizon,
                bytes / 1e9,
                Self::MAX_POOL_BYTES / 1e9
            ));
        }
        if self.chunk_size == 0 {
            return bad("chunk_size must be >= 1".to_owned());
        }
        if self.flush_interval.is_zero() {
            return bad("flush_interval must be > 0".to_owned());
        }
        Ok(())
    }
}

/// What a finished log holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogSummary {
    /// The file.
    pub path: PathBuf,
    /// Samples queued by `record`.
    pub recorded: u64,
    /// Samples dropped because no free slot was available.
    pub dropped: u64,
    /// Samples the writer wrote (equals `recorded` unless writing failed).
    pub written: u64,
    /// MCAP messages written (five per sample).
    pub messages: u64,
    /// File size, bytes.
    pub bytes: u64,
}

/// Writes a run to an MCAP file from a non-real-time thread (DESIGN §8).
///
/// `record`/`record_with` (via [`LogSink`]) never block, lock or allocate (§9): they
/// take an empty sample from one ring, fill it and push it to the other. The writer
/// thread serialises, writes, and returns the sample. `finish` (or `Drop`) writes the
/// summary and index and joins the thread.
pub struct McapLogger {
    pool: RecordPool<LogSample>,
    axis_count: usize,
}

impl std::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.pool.path())
            .field("recorded", &self.pool.recorded())
            .field("dropped", &self.pool.dropped())
            .finish_non_exhaustive()
    }
}

impl McapLogger {
    /// Creates (truncates) the file, writes the header, schemas and channels, allocates
    /// the sample pool and starts the writer thread.
    pub fn create(path: impl AsRef<Path>, config: LoggerConfig) -> Result<Self, LogError> {
        config.validate()?;
        let path = path.as_ref().to_path_buf();
        let mut writer = open_writer(&path, config.compression, "")?;
        let mut ids = [0u16; GROUPS.len()];
        for (id, group) in ids.iter_mut().zip(GROUPS) {
            let schema = serde_json::to_vec(&group.schema(&config.axis_names))?;
            let schema_id = writer.add_schema(group.schema_name(), "jsonschema", &schema)?;
            let mut meta = BTreeMap::new();
            meta.insert("axes".to_owned(), config.axis_names.join(","));
            meta.insert("horizon".to_owned(), config.horizon.to_string());
            *id = writer.add_channel(schema_id, group.topic(), "json", &meta)?;
        }
        if !config.metadata.is_empty() {
            writer.write_metadata(&mcap::records::Metadata {
                name: "poise.run".to_owned(),
                metadata: config.metadata.clone(),
            })?;
        }
        let axis_count = config.axis_names.len();
        let samples = (0..config.capacity)
            .map(|_| LogSample::new(config.horizon, axis_count))
            .collect();
        let policy = FlushPolicy {
            when_full: config.when_full,
            chunk_size: config.chunk_size,
            flush_interval: config.flush_interval,
        };
        let channels = LipmChannels {
            ids,
            axis_names: config.axis_names,
            horizon: config.horizon,
            buf: Vec::with_capacity(64 * 1024),
        };
        let pool = RecordPool::start(path, writer, channels, samples, policy, "poise-mcap")?;
        Ok(Self { pool, axis_count })
    }

    /// Samples dropped so far because the writer lagged by `capacity` ticks.
    pub fn dropped(&self) -> u64 {
        self.pool.dropped()
    }

    /// Samples queued so far.
    pub fn recorded(&self) -> u64 {
        self.pool.recorded()
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        self.pool.path()
    }

    /// Drains every queued sample, writes the summary section and footer, and joins the
    /// writer thread. Not for the control path: it waits for the writer.
    pub fn finish(mut self) -> Result<LogSummary, LogError> {
        self.pool.finish()
    }
}

impl LogSink for McapLogger {
    fn record_with<F: FnOnce(&mut LogSample)>(&mut self, fill: F) -> bool {
        let axis_count = self.axis_count;
        self.pool.record_with(|sample| {
            sample.axis_count = axis_count;
            fill(sample);
        })
    }
}

/// The writer thread's view of a LIPM log: one channel per signal group.
pub(crate) struct LipmChannels {
    ids: [u16; GROUPS.len()],
    axis_names: Vec<String>,
    horizon: usize,
    buf: Vec<u8>,
}

impl PooledRecord for LogSample {
    type Channels = LipmChannels;

    /// One sample's five messages.
    fn write(
        &self,
        writer: &mut McapWriter,
        channels: &mut LipmChannels,
        sequence: u32,
    ) -> Result<WriteCount, LogError> {
        let time = time_ns(self.t);
        let mut count = WriteCount::default();
        for (&channel_id, group) in channels.ids.iter().zip(GROUPS) {
            encode(&mut channels.buf, group, self, &channels.axis_names)?;
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence,
                log_time: time,
                publish_time: time,
            };
            writer.write_to_known_channel(&header, &channels.buf)?;
            count.bytes += channels.buf.len() as u64;
            count.messages += 1;
        }
        Ok(count)
    }

    /// Undoes any change of length of the predicted COP by the producer.
    fn restore(&mut self, channels: &LipmChannels) {
        for axis in &mut self.axes {
            axis.predicted_cop.resize(channels.horizon, 0.0);
        }
    }
}
