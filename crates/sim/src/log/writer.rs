//! [`McapLogger`]: the real-time producer side and the writer thread behind it.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rtrb::{Consumer, Producer, RingBuffer};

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

/// Settings of an [`McapLogger`]; every buffer is sized from them at `create`.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggerConfig {
    /// MPC horizon N: the length of each axis' predicted COP.
    pub horizon: usize,
    /// The live axes' names, in sample order (1 or 2, e.g. `["x", "y"]`).
    pub axis_names: Vec<String>,
    /// Samples in the pool: how many ticks the writer may lag before ticks are dropped.
    pub capacity: usize,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// A chunk is finished and handed to the OS at least this often while data comes,
    /// bounding what a killed process loses.
    pub flush_interval: Duration,
    /// Chunk compression.
    pub compression: LogCompression,
    /// Free-form run description, written as the file's `poise.run` metadata.
    pub metadata: BTreeMap<String, String>,
}

impl Default for LoggerConfig {
    fn default() -> Self {
        Self {
            horizon: 250,
            axis_names: vec!["x".to_owned(), "y".to_owned()],
            capacity: 1024,
            chunk_size: 1 << 20,
            flush_interval: Duration::from_secs(1),
            compression: LogCompression::Zstd,
            metadata: BTreeMap::new(),
        }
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
    free: Consumer<LogSample>,
    filled: Producer<LogSample>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<WriterStats, LogError>>>,
    path: PathBuf,
    axis_count: usize,
    recorded: u64,
    dropped: u64,
}

impl std::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.path)
            .field("recorded", &self.recorded)
            .field("dropped", &self.dropped)
            .finish_non_exhaustive()
    }
}

impl McapLogger {
    /// Creates (truncates) the file, writes the header, schemas and channels, allocates
    /// the sample pool and starts the writer thread.
    pub fn create(path: impl AsRef<Path>, config: LoggerConfig) -> Result<Self, LogError> {
        config.validate()?;
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path)?;
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("poise-sim ", env!("CARGO_PKG_VERSION")))
            .compression(match config.compression {
                LogCompression::None => None,
                LogCompression::Zstd => Some(mcap::Compression::Zstd),
            })
            // We end chunks ourselves (size or time) and flush right after each.
            .chunk_size(None)
            // Buffered chunks: a chunk reaches the file whole, never half-written with
            // placeholder lengths, which keeps a killed file readable.
            .disable_seeking(true)
            .compression_threads(0);
        let mut writer = mcap::Writer::with_options(BufWriter::new(file), options)?;
        let mut channels = [0u16; GROUPS.len()];
        for (id, group) in channels.iter_mut().zip(GROUPS) {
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
        // Header, schemas and channels reach the file now, before any message.
        writer.flush()?;

        let axis_count = config.axis_names.len();
        let (mut free_tx, free_rx) = RingBuffer::new(config.capacity);
        let (filled_tx, filled_rx) = RingBuffer::new(config.capacity);
        for _ in 0..config.capacity {
            if free_tx.push(LogSample::new(config.horizon, axis_count)).is_err() {
                return Err(LogError::Config("sample pool overflow".to_owned()));
            }
        }
        let stop = Arc::new(AtomicBool::new(false));
        let worker = Worker {
            writer,
            channels,
            free: free_tx,
            filled: filled_rx,
            stop: Arc::clone(&stop),
            buf: Vec::with_capacity(64 * 1024),
            config,
            stats: WriterStats::default(),
        };
        let thread = std::thread::Builder::new()
            .name("poise-mcap".to_owned())
            .spawn(move || worker.run())?;
        Ok(Self {
            free: free_rx,
            filled: filled_tx,
            stop,
            thread: Some(thread),
            path,
            axis_count,
            recorded: 0,
            dropped: 0,
        })
    }

    /// Samples dropped so far because the writer lagged by `capacity` ticks.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Samples queued so far.
    pub fn recorded(&self) -> u64 {
        self.recorded
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Drains every queued sample, writes the summary section and footer, and joins the
    /// writer thread. Not for the control path: it waits for the writer.
    pub fn finish(mut self) -> Result<LogSummary, LogError> {
        let stats = self.stop_and_join()?;
        Ok(LogSummary {
            bytes: std::fs::metadata(&self.path)?.len(),
            path: self.path.clone(),
            recorded: self.recorded,
            dropped: self.dropped,
            written: stats.samples,
            messages: stats.messages,
        })
    }

    fn stop_and_join(&mut self) -> Result<WriterStats, LogError> {
        self.stop.store(true, Ordering::Release);
        match self.thread.take() {
            Some(thread) => thread.join().map_err(|_| LogError::WriterPanicked)?,
            None => Ok(WriterStats::default()),
        }
    }
}

impl LogSink for McapLogger {
    fn record_with<F: FnOnce(&mut LogSample)>(&mut self, fill: F) -> bool {
        let Ok(mut sample) = self.free.pop() else {
            self.dropped += 1;
            return false;
        };
        sample.axis_count = self.axis_count;
        fill(&mut sample);
        // Cannot fail: the pool holds `capacity` samples and this ring has that many
        // slots. Should it, the sample is lost and counted, never waited for.
        if self.filled.push(sample).is_err() {
            self.dropped += 1;
            return false;
        }
        self.recorded += 1;
        true
    }
}

impl Drop for McapLogger {
    /// Finalises the file (errors are lost; call `finish` to see them).
    fn drop(&mut self) {
        let _ = self.stop_and_join();
    }
}

#[derive(Debug, Default, Clone, Copy)]
struct WriterStats {
    samples: u64,
    messages: u64,
}

/// The writer thread's state. It may allocate and block freely.
struct Worker {
    writer: mcap::Writer<BufWriter<File>>,
    channels: [u16; GROUPS.len()],
    free: Producer<LogSample>,
    filled: Consumer<LogSample>,
    stop: Arc<AtomicBool>,
    buf: Vec<u8>,
    config: LoggerConfig,
    stats: WriterStats,
}

/// How long the writer sleeps when no sample is waiting. The producer never wakes it
/// (that would be a syscall on the control path); at 100 Hz ticks this keeps the lag
/// to a tick or two.
const IDLE_SLEEP: Duration = Duration::from_millis(2);

impl Worker {
    fn run(mut self) -> Result<WriterStats, LogError> {
        let mut error = None;
        let mut unflushed = 0u64;
        let mut last_flush = Instant::now();
        loop {
            match self.filled.pop() {
                Ok(mut sample) => {
                    if error.is_none() {
                        match self.write(&sample) {
                            Ok(bytes) => unflushed += bytes,
                            Err(err) => error = Some(err),
                        }
                    }
                    // Undo any change of length by the producer (may allocate: we may).
                    for axis in &mut sample.axes {
                        axis.predicted_cop.resize(self.config.horizon, 0.0);
                    }
                    // Cannot fail: at most `capacity` samples exist.
                    let _ = self.free.push(sample);
                }
                Err(_) if self.stop.load(Ordering::Acquire) => {
                    // Everything pushed before the stop flag is visible now.
                    if self.filled.is_empty() {
                        break;
                    }
                    continue;
                }
                Err(_) => std::thread::sleep(IDLE_SLEEP),
            }
            let due = unflushed >= self.config.chunk_size
                || (unflushed > 0 && last_flush.elapsed() >= self.config.flush_interval);
            if due && error.is_none() {
                // Ends the chunk and pushes it and its message indexes to the OS.
                if let Err(err) = self.writer.flush() {
                    error = Some(err.into());
                }
                unflushed = 0;
                last_flush = Instant::now();
            }
        }
        if let Some(err) = error {
            return Err(err);
        }
        self.writer.finish()?;
        self.writer.into_inner().flush()?;
        Ok(self.stats)
    }

    /// Writes one sample's five messages; returns the JSON bytes written.
    fn write(&mut self, sample: &LogSample) -> Result<u64, LogError> {
        let time = time_ns(sample.t);
        let sequence = self.stats.samples as u32;
        let mut bytes = 0;
        for (&channel_id, group) in self.channels.iter().zip(GROUPS) {
            encode(&mut self.buf, group, sample, &self.config.axis_names)?;
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence,
                log_time: time,
                publish_time: time,
            };
            self.writer.write_to_known_channel(&header, &self.buf)?;
            bytes += self.buf.len() as u64;
            self.stats.messages += 1;
        }
        self.stats.samples += 1;
        Ok(bytes)
    }
}
