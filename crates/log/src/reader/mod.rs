//! Reads a poise MCAP log, finalised or cut short, back into columns per channel.

mod columns;

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde_json::Value;

use self::columns::ChannelBuilder;
pub use self::columns::{ChannelData, Column};
use super::ros2::decode::Schema;
use super::LogError;

/// A log read back.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LogData {
    /// Channels by topic (`/state`, ...). JSON channels only.
    pub channels: BTreeMap<String, ChannelData>,
    /// Messages read, all channels.
    pub messages: u64,
    /// Why reading stopped early: the file is unfinalised or cut (e.g. the process was
    /// killed). `None` for a complete file. Everything before that point was read.
    pub truncated: Option<String>,
    /// Messages not decoded, by topic: channels of another encoding than JSON, and
    /// JSON messages that do not parse. The rest of the log is read all the same.
    pub skipped: BTreeMap<String, Skipped>,
}

/// The messages of one topic [`read_log`] could not decode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Skipped {
    pub count: u64,
    /// Why the first of them was skipped.
    pub reason: String,
}

impl LogData {
    /// A channel by topic.
    pub fn channel(&self, topic: &str) -> Option<&ChannelData> {
        self.channels.get(topic)
    }
}

/// Reads every JSON message of an MCAP file into columns per channel.
///
/// Streams the file from the start rather than trusting the summary, so a file whose
/// writer was killed reads up to its last complete record; the reason it ended early
/// is in [`LogData::truncated`]. A message it cannot decode (another encoding than
/// JSON, or JSON that does not parse) is counted in [`LogData::skipped`] and the rest is
/// read. A path that is not a regular file (a FIFO, a directory, a device: reading it
/// could block or never end) or a file that does not start as MCAP is an error.
pub fn read_log(path: impl AsRef<Path>) -> Result<LogData, LogError> {
    let path = path.as_ref();
    if !std::fs::metadata(path)?.is_file() {
        return Err(LogError::Format(format!("{} is not a regular file", path.display())));
    }
    let bytes = std::fs::read(path)?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(LogError::Format("no MCAP magic at the start".to_owned()));
    }
    let mut data = LogData::default();
    // Damaged chunks the `mcap` crate (0.26) cannot take are cut off first, and the
    // log reads as cut there (`tests/fuzz_read.rs` found both): a chunk claiming a
    // huge uncompressed size makes it allocate that much, which aborts the process,
    // and a record longer than its uncompressed chunk underflows its bookkeeping
    // (a panic in debug builds). Any other panic of the reader is caught the same way.
    let (readable, damage) = sound_prefix(&bytes);
    let mut channels = BTreeMap::new();
    let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_messages(&bytes[..readable], &mut data, &mut channels)
    }));
    data.channels = channels
        .into_iter()
        .map(|(topic, b)| (topic, ChannelBuilder::finish(b)))
        .collect();
    match read {
        Ok(result) => result?,
        Err(_) => {
            data.truncated = Some("a malformed record the MCAP reader could not parse (it panicked)".to_owned());
        }
    }
    if let Some(damage) = damage {
        data.truncated.get_or_insert(damage);
    }
    Ok(data)
}

/// The most a chunk may claim to decompress to: 1 GiB, and at most 1000 times its
/// compressed size plus 1 MiB (zstd on poise's JSON reaches about 10×).
fn chunk_size_limit(compressed: u64) -> u64 {
    (compressed.saturating_mul(1000).saturating_add(1 << 20)).min(1 << 30)
}

/// The offset of the first record of `records` that runs past its end, if one does.
fn first_overrun(records: &[u8]) -> Option<usize> {
    let mut r = 0;
    while r < records.len() {
        let len = records
            .get(r + 1..r + 9)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0xff; 8])));
        match len
            .and_then(|l| usize::try_from(l).ok())
            .and_then(|l| (r + 9).checked_add(l))
            .filter(|&e| e <= records.len())
        {
            Some(e) => r = e,
            None => return Some(r),
        }
    }
    None
}

/// The length of the longest prefix of an MCAP file whose chunks are sound, and
/// why the rest was cut, if it was: a plausible uncompressed size, content that
/// decompresses to it, and records that tile it. Records are `opcode u8, length u64 LE`; a
/// chunk (opcode 6) holds start and end times (u64), the uncompressed size (u64)
/// and CRC (u32), the compression (u32-prefixed string) and its records
/// (u64-prefixed bytes). A record running past the end of the file cuts it there.
fn sound_prefix(bytes: &[u8]) -> (usize, Option<String>) {
    const CHUNK: u8 = 0x06;
    let u64_at = |at: usize| -> Option<u64> { Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?)) };
    let u32_at = |at: usize| -> Option<u32> { Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?)) };
    let mut at = mcap::MAGIC.len();
    while let (Some(&opcode), Some(len)) = (bytes.get(at), u64_at(at + 1)) {
        let body = at + 9;
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|l| body.checked_add(l))
            .filter(|&e| e <= bytes.len())
        else {
            // A record cut by the end of the file (a killed writer's last chunk): the
            // reader would still take a chunk's header at its word and allocate the
            // size it claims, so the file reads as cut here.
            return (
                at,
                Some(format!(
                    "the record at byte {at} runs past the end of the file: read up to it"
                )),
            );
        };
        if opcode == CHUNK {
            let cut = |why: String| {
                (
                    at,
                    Some(format!("the chunk at byte {at} is damaged ({why}): read up to it")),
                )
            };
            let (Some(size), Some(name_len)) = (u64_at(body + 16), u32_at(body + 28)) else {
                return cut("a short header".into());
            };
            let name_end = body + 32 + name_len as usize;
            let Some(records_len) = u64_at(name_end).filter(|_| name_end + 8 <= end) else {
                return cut("a short header".into());
            };
            let records = name_end + 8;
            if records_len > (end - records) as u64 {
                return cut(format!("{records_len} bytes of records in a {len}-byte chunk"));
            }
            let compression = &bytes[body + 32..name_end];
            let stored = &bytes[records..records + records_len as usize];
            if size > chunk_size_limit(records_len) {
                return cut(format!("{size} bytes uncompressed from {records_len}"));
            }
            // The chunk's records, decompressed (bounded by its claimed size).
            let content: std::borrow::Cow<'_, [u8]> = match compression {
                b"" => std::borrow::Cow::Borrowed(stored),
                b"zstd" => match zstd::bulk::decompress(stored, size as usize) {
                    Ok(c) => std::borrow::Cow::Owned(c),
                    Err(e) => return cut(format!("zstd: {e}")),
                },
                // Another compression: the reader refuses it with its name.
                _ => {
                    at = end;
                    continue;
                }
            };
            if content.len() as u64 != size {
                return cut(format!(
                    "{} bytes of records where the header says {size}",
                    content.len()
                ));
            }
            if let Some(r) = first_overrun(&content) {
                return cut(format!("its record at offset {r} runs past the chunk"));
            }
        }
        at = end;
    }
    (bytes.len(), None)
}

/// Streams every message of `bytes` into `data` (see [`read_log`]).
fn read_messages(
    bytes: &[u8],
    data: &mut LogData,
    channels: &mut BTreeMap<String, ChannelBuilder>,
) -> Result<(), LogError> {
    // The parsed ros2msg schema of each CDR channel (or why it does not parse).
    let mut ros2: HashMap<u16, Result<Schema, String>> = HashMap::new();
    for message in mcap::MessageStream::new(bytes)? {
        let message = match message {
            Ok(message) => message,
            Err(err) => {
                data.truncated = Some(err.to_string());
                break;
            }
        };
        let topic = &message.channel.topic;
        let mut skip = |reason: String| {
            let s = data.skipped.entry(topic.clone()).or_default();
            if s.count == 0 {
                s.reason = reason;
            }
            s.count += 1;
        };
        let value: Value = match message.channel.message_encoding.as_str() {
            "json" => match serde_json::from_slice(&message.data) {
                Ok(value) => value,
                Err(err) => {
                    skip(format!(
                        "the message at log time {} ns is not JSON: {err}",
                        message.log_time
                    ));
                    continue;
                }
            },
            "cdr" => {
                let schema = ros2
                    .entry(message.channel.id)
                    .or_insert_with(|| match &message.channel.schema {
                        Some(s) if s.encoding == "ros2msg" => Schema::parse(&s.name, &String::from_utf8_lossy(&s.data))
                            .map_err(|e| format!("its ros2msg schema `{}` does not parse: {e}", s.name)),
                        Some(s) => Err(format!(
                            "CDR with a `{}` schema is not decoded (ros2msg only)",
                            s.encoding
                        )),
                        None => Err("CDR without a schema is not decoded".to_owned()),
                    });
                let decoded = match schema {
                    Ok(schema) => schema.decode(&message.data),
                    Err(why) => Err(why.clone()),
                };
                match decoded {
                    Ok(value) => value,
                    Err(err) => {
                        skip(format!("the message at log time {} ns: {err}", message.log_time));
                        continue;
                    }
                }
            }
            other => {
                skip(format!("encoding `{other}` is not decoded (JSON and ROS 2 CDR only)"));
                continue;
            }
        };
        channels
            .entry(message.channel.topic.clone())
            .or_default()
            .push(message.log_time, &value);
        data.messages += 1;
    }
    Ok(())
}
