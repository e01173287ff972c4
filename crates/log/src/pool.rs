//! The machinery every poise MCAP logger shares (DESIGN §8, kept off the control path
//! by §9): a pool of preallocated records circulating between the caller's thread and
//! a writer thread over two lock-free SPSC rings, and the writer thread itself.
//!
//! The caller takes an empty record from one ring, fills it in place and pushes it to
//! the other; it never blocks, locks or allocates, and when no empty record is free it
//! drops the tick and counts it. The writer thread serialises each record (see
//! [`PooledRecord`]), ends a chunk and hands it to the OS at least every
//! `flush_interval` so that a killed process leaves a file readable up to its last
//! chunk, and on `finish` writes the summary and index.
//!
//! [`McapLogger`](super::McapLogger) (the LIPM runs) and
//! [`RobotLogger`](super::RobotLogger) (the multibody plant, for Foxglove's 3D panel)
//! are thin types over [`RecordPool`].

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rtrb::{Consumer, Producer, RingBuffer};

use super::writer::{LogCompression, LogSummary};
use super::LogError;

/// The MCAP writer every logger writes through.
pub(crate) type McapWriter = mcap::Writer<BufWriter<File>>;

/// Creates (truncates) `path` and opens an MCAP writer on it whose chunks reach the
/// file whole: we end chunks ourselves (by size or time) and flush right after each,
/// so a killed process never leaves a half-written chunk with placeholder lengths.
/// `profile` is the header's (`ros2` for a ROS 2 bag, else empty).
pub(crate) fn open_writer(path: &Path, compression: LogCompression, profile: &str) -> Result<McapWriter, LogError> {
    let file = File::create(path)?;
    let options = mcap::WriteOptions::new()
        .profile(profile)
        .library(concat!("poise-sim ", env!("CARGO_PKG_VERSION")))
        .compression(match compression {
            LogCompression::None => None,
            LogCompression::Zstd => Some(mcap::Compression::Zstd),
        })
        .chunk_size(None)
        .disable_seeking(true)
        .compression_threads(0);
    Ok(mcap::Writer::with_options(BufWriter::new(file), options)?)
}

/// A record type a [`RecordPool`] carries: filled on the caller's thread, serialised
/// on the writer thread.
pub(crate) trait PooledRecord: Send + 'static {
    /// What the writer thread needs to serialise a record: channel ids, names, scratch.
    type Channels: Send + 'static;

    /// Writes this record's messages with MCAP sequence number `sequence`; returns the
    /// message bytes and the number of messages written.
    fn write(
        &self,
        writer: &mut McapWriter,
        channels: &mut Self::Channels,
        sequence: u32,
    ) -> Result<WriteCount, LogError>;

    /// Undoes whatever the caller may have changed in the record's shape (a buffer's
    /// length), before it goes back to the pool. Runs on the writer thread: it may
    /// allocate.
    fn restore(&mut self, channels: &Self::Channels);
}

/// What one record's write produced.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WriteCount {
    pub bytes: u64,
    pub messages: u64,
}

impl WriteCount {
    /// Writes one encoded message on `channel_id` at `time` (log and publish time)
    /// and counts it.
    pub fn put(
        &mut self,
        writer: &mut McapWriter,
        channel_id: u16,
        sequence: u32,
        time: u64,
        message: &[u8],
    ) -> Result<(), LogError> {
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: time,
            publish_time: time,
        };
        writer.write_to_known_channel(&header, message)?;
        self.bytes += message.len() as u64;
        self.messages += 1;
        Ok(())
    }
}

/// Counts of a finished writer thread.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct WriterStats {
    pub records: u64,
    pub messages: u64,
}

/// The caller's end of a pool of `R`, and the writer thread behind it.
pub(crate) struct RecordPool<R: PooledRecord> {
    free: Consumer<R>,
    filled: Producer<R>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<WriterStats, LogError>>>,
    path: PathBuf,
    recorded: u64,
    dropped: u64,
    when_full: WhenFull,
}

/// How often the writer thread hands a chunk to the OS, and what a full pool does.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FlushPolicy {
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// A chunk is finished at least this often while data comes.
    pub flush_interval: Duration,
    /// What `record_with` does when the writer lags by the whole pool.
    pub when_full: WhenFull,
}

/// What recording does when the writer thread lags by the whole pool.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum WhenFull {
    /// Drop the record and count it: recording never blocks (a real-time loop).
    #[default]
    Drop,
    /// Wait for the writer to free a record, so none is lost (an offline run, whose
    /// clock is not the wall's). A record is dropped only if the writer has stopped.
    Wait,
}

impl<R: PooledRecord> RecordPool<R> {
    /// Moves `records` into the pool (their count is the pool's capacity) and starts
    /// the writer thread on `writer`, whose header, schemas and channels are written.
    pub fn start(
        path: PathBuf,
        mut writer: McapWriter,
        channels: R::Channels,
        records: Vec<R>,
        policy: FlushPolicy,
        thread_name: &str,
    ) -> Result<Self, LogError> {
        if records.is_empty() {
            return Err(LogError::Config("capacity must be >= 1".to_owned()));
        }
        // Header, schemas and channels reach the file now, before any message.
        writer.flush()?;
        let capacity = records.len();
        let (mut free_tx, free_rx) = RingBuffer::new(capacity);
        let (filled_tx, filled_rx) = RingBuffer::new(capacity);
        for record in records {
            if free_tx.push(record).is_err() {
                return Err(LogError::Config("record pool overflow".to_owned()));
            }
        }
        let stop = Arc::new(AtomicBool::new(false));
        let worker = Worker {
            writer,
            channels,
            free: free_tx,
            filled: filled_rx,
            stop: Arc::clone(&stop),
            policy,
            stats: WriterStats::default(),
        };
        let thread = std::thread::Builder::new()
            .name(thread_name.to_owned())
            .spawn(move || worker.run())?;
        Ok(Self {
            free: free_rx,
            filled: filled_tx,
            stop,
            thread: Some(thread),
            path,
            recorded: 0,
            dropped: 0,
            when_full: policy.when_full,
        })
    }

    /// Fills a free record in place and queues it; never allocates. With
    /// [`WhenFull::Drop`] it never blocks: it returns false (and counts a drop) when no
    /// record is free, and `fill` is not called. With [`WhenFull::Wait`] it waits for
    /// the writer to free one (sleeping 50 µs at a time), dropping only if the writer
    /// thread has ended.
    pub fn record_with<F: FnOnce(&mut R)>(&mut self, fill: F) -> bool {
        let mut record = loop {
            match self.free.pop() {
                Ok(record) => break record,
                Err(_)
                    if self.when_full == WhenFull::Wait && self.thread.as_ref().is_some_and(|t| !t.is_finished()) =>
                {
                    std::thread::sleep(Duration::from_micros(50));
                }
                Err(_) => {
                    self.dropped += 1;
                    return false;
                }
            }
        };
        fill(&mut record);
        // Cannot fail: the pool holds `capacity` records and this ring has that many
        // slots. Should it, the record is lost and counted, never waited for.
        if self.filled.push(record).is_err() {
            self.dropped += 1;
            return false;
        }
        self.recorded += 1;
        true
    }

    /// Records queued so far.
    pub fn recorded(&self) -> u64 {
        self.recorded
    }

    /// Records dropped so far because the writer lagged by the pool's capacity.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Drains the queue, finalises the file, joins the writer thread and sums up.
    pub fn finish(&mut self) -> Result<LogSummary, LogError> {
        let stats = self.stop_and_join()?;
        Ok(LogSummary {
            bytes: std::fs::metadata(&self.path)?.len(),
            path: self.path.clone(),
            recorded: self.recorded,
            dropped: self.dropped,
            written: stats.records,
            messages: stats.messages,
        })
    }

    /// Drains the queue, finalises the file and joins the writer thread.
    fn stop_and_join(&mut self) -> Result<WriterStats, LogError> {
        self.stop.store(true, Ordering::Release);
        match self.thread.take() {
            Some(thread) => thread.join().map_err(|_| LogError::WriterPanicked)?,
            None => Ok(WriterStats::default()),
        }
    }
}

impl<R: PooledRecord> Drop for RecordPool<R> {
    /// Finalises the file (errors are lost; the loggers' `finish` reports them).
    fn drop(&mut self) {
        let _ = self.stop_and_join();
    }
}

/// The writer thread's state. It may allocate and block freely.
struct Worker<R: PooledRecord> {
    writer: McapWriter,
    channels: R::Channels,
    free: Producer<R>,
    filled: Consumer<R>,
    stop: Arc<AtomicBool>,
    policy: FlushPolicy,
    stats: WriterStats,
}

/// How long the writer sleeps when no record is waiting. The producer never wakes it
/// (that would be a syscall on the control path); at 100 Hz ticks this keeps the lag
/// to a tick or two.
const IDLE_SLEEP: Duration = Duration::from_millis(2);

impl<R: PooledRecord> Worker<R> {
    fn run(mut self) -> Result<WriterStats, LogError> {
        let mut error = None;
        let mut unflushed = 0u64;
        let mut last_flush = Instant::now();
        loop {
            match self.filled.pop() {
                Ok(mut record) => {
                    if error.is_none() {
                        let sequence = self.stats.records as u32;
                        match record.write(&mut self.writer, &mut self.channels, sequence) {
                            Ok(count) => {
                                unflushed += count.bytes;
                                self.stats.records += 1;
                                self.stats.messages += count.messages;
                            }
                            Err(err) => error = Some(err),
                        }
                    }
                    record.restore(&self.channels);
                    // Cannot fail: at most `capacity` records exist.
                    let _ = self.free.push(record);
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
            let due = unflushed >= self.policy.chunk_size
                || (unflushed > 0 && last_flush.elapsed() >= self.policy.flush_interval);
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
}
