//! Reads a poise MCAP log, finalised or cut short, back into columns per channel.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

use super::LogError;

/// One column of a channel: one entry per message.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Numbers (integers included); `null` reads as NaN.
    Numbers(Vec<f64>),
    /// Strings.
    Texts(Vec<String>),
    /// A fixed-width array per message, row-major: `values.len() == rows * width`.
    /// Shorter rows are padded with NaN, longer ones cut to the first row's width.
    Rows { width: usize, values: Vec<f64> },
}

impl Column {
    /// Messages in the column.
    pub fn len(&self) -> usize {
        match self {
            Column::Numbers(v) => v.len(),
            Column::Texts(v) => v.len(),
            Column::Rows { width, values } => values.len().checked_div(*width).unwrap_or(0),
        }
    }

    /// True when the column holds no message.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The numbers, if this is a number column.
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            Column::Numbers(v) => Some(v),
            _ => None,
        }
    }

    /// The strings, if this is a string column.
    pub fn texts(&self) -> Option<&[String]> {
        match self {
            Column::Texts(v) => Some(v),
            _ => None,
        }
    }

    /// Row `i` of an array column.
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        match self {
            Column::Rows { width, values } => values.get(i * width..(i + 1) * width),
            _ => None,
        }
    }

    fn pad_to(&mut self, rows: usize) {
        match self {
            Column::Numbers(v) => v.resize(rows, f64::NAN),
            Column::Texts(v) => v.resize(rows, String::new()),
            Column::Rows { width, values } => values.resize(rows * *width, f64::NAN),
        }
    }
}

/// The messages of one channel, flattened: `t`, then `axis.field` (e.g. `x.xd`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ChannelData {
    /// Messages read.
    pub rows: usize,
    /// MCAP log time of each message, ns.
    pub log_time_ns: Vec<u64>,
    /// Columns by flattened field name.
    pub columns: BTreeMap<String, Column>,
}

impl ChannelData {
    /// A number column by name.
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        self.columns.get(name)?.numbers()
    }

    fn push(&mut self, log_time: u64, message: &Value) {
        let row = self.rows;
        flatten(&mut self.columns, row, "", message);
        self.rows += 1;
        self.log_time_ns.push(log_time);
        for column in self.columns.values_mut() {
            column.pad_to(self.rows);
        }
    }
}

fn flatten(columns: &mut BTreeMap<String, Column>, row: usize, prefix: &str, value: &Value) {
    let Value::Object(map) = value else {
        return;
    };
    for (key, value) in map {
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            Value::Object(_) => flatten(columns, row, &name, value),
            Value::Array(items) => {
                let width = items.len();
                let column = columns.entry(name).or_insert_with(|| Column::Rows {
                    width,
                    values: vec![f64::NAN; row * width],
                });
                if let Column::Rows { width, values } = column {
                    values.extend(items.iter().take(*width).map(number));
                    values.resize((row + 1) * *width, f64::NAN);
                }
            }
            Value::String(s) => {
                let column = columns
                    .entry(name)
                    .or_insert_with(|| Column::Texts(vec![String::new(); row]));
                if let Column::Texts(v) = column {
                    v.push(s.clone());
                }
            }
            other => {
                let column = columns
                    .entry(name)
                    .or_insert_with(|| Column::Numbers(vec![f64::NAN; row]));
                if let Column::Numbers(v) = column {
                    v.push(number(other));
                }
            }
        }
    }
}

fn number(value: &Value) -> f64 {
    match value {
        Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
        Value::Bool(b) => f64::from(u8::from(*b)),
        _ => f64::NAN,
    }
}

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
    for message in mcap::MessageStream::new(&bytes)? {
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
        if message.channel.message_encoding != "json" {
            skip(format!(
                "encoding `{}` is not decoded (JSON only)",
                message.channel.message_encoding
            ));
            continue;
        }
        let value: Value = match serde_json::from_slice(&message.data) {
            Ok(value) => value,
            Err(err) => {
                skip(format!(
                    "the message at log time {} ns is not JSON: {err}",
                    message.log_time
                ));
                continue;
            }
        };
        data.channels
            .entry(message.channel.topic.clone())
            .or_default()
            .push(message.log_time, &value);
        data.messages += 1;
    }
    Ok(data)
}
