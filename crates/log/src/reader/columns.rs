//! JSON messages into columns: one entry per message, every value kept.
//!
//! A message's fields flatten to dotted names (`x.xd`, `header.stamp.sec`). Numbers
//! (and booleans, as 0/1) make a number column, strings a text column. An array of
//! numbers or of strings makes an array column, one array per message. An array of
//! objects is a table: each of its fields becomes an array column of its own under
//! the array's name (`/tf`'s `transforms.child_frame_id` holds the frame names and
//! `transforms.translation.x` the offsets, one entry per transform), to any depth.
//! Arrays whose length changes between messages are padded to the longest (NaN for
//! numbers, "" for text). A field whose kind changes between messages (a number in
//! one, a string in the next) is kept as the JSON values themselves. `null` is a
//! missing value: NaN in a number column, and no reason to change a column's kind.

use std::collections::BTreeMap;

use serde_json::Value;

/// One column of a channel: one entry per message.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Numbers (integers and booleans included); missing and `null` read as NaN.
    Numbers(Vec<f64>),
    /// Strings; missing reads as "".
    Texts(Vec<String>),
    /// An array of numbers per message, all padded (NaN) to `shape`, row-major:
    /// `values.len() == rows * shape.iter().product()`.
    Arrays { shape: Vec<usize>, values: Vec<f64> },
    /// An array of strings per message, all padded ("") to `shape`, row-major.
    TextArrays { shape: Vec<usize>, values: Vec<String> },
    /// The JSON value of each message, for a field of no single kind (`Null` where
    /// a message lacks it).
    Values(Vec<Value>),
}

impl Column {
    /// Messages in the column.
    pub fn len(&self) -> usize {
        match self {
            Column::Numbers(v) => v.len(),
            Column::Texts(v) => v.len(),
            Column::Arrays { shape, values } => values.len().checked_div(shape.iter().product()).unwrap_or(0),
            Column::TextArrays { shape, values } => values.len().checked_div(shape.iter().product()).unwrap_or(0),
            Column::Values(v) => v.len(),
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

    /// The strings, if this is a text column.
    pub fn texts(&self) -> Option<&[String]> {
        match self {
            Column::Texts(v) => Some(v),
            _ => None,
        }
    }

    /// The shape of one message's array, if this is an array column.
    pub fn shape(&self) -> Option<&[usize]> {
        match self {
            Column::Arrays { shape, .. } | Column::TextArrays { shape, .. } => Some(shape),
            _ => None,
        }
    }

    /// Message `i`'s array of a number-array column, row-major.
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        match self {
            Column::Arrays { shape, values } => message(shape, values, i),
            _ => None,
        }
    }

    /// Message `i`'s array of a text-array column, row-major.
    pub fn text_row(&self, i: usize) -> Option<&[String]> {
        match self {
            Column::TextArrays { shape, values } => message(shape, values, i),
            _ => None,
        }
    }
}

/// Message `i`'s block of a row-major array column whose messages have `shape`.
fn message<'a, T>(shape: &[usize], values: &'a [T], i: usize) -> Option<&'a [T]> {
    let width: usize = shape.iter().product();
    values.get(i * width..(i + 1) * width)
}

/// The messages of one channel, flattened into columns by dotted field name.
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
}

/// One field of one message, before the column's kind is settled.
#[derive(Debug, Clone, PartialEq)]
enum Cell {
    Null,
    /// An empty array: no values, and no kind of its own.
    Empty,
    Number(f64),
    Text(String),
    Numbers {
        shape: Vec<usize>,
        values: Vec<f64>,
    },
    Texts {
        shape: Vec<usize>,
        values: Vec<String>,
    },
    Value(Value),
}

/// A channel being read: each field's cells, one per message (`None`: absent).
#[derive(Debug, Default)]
pub(super) struct ChannelBuilder {
    log_time_ns: Vec<u64>,
    fields: BTreeMap<String, Vec<Option<Cell>>>,
}

impl ChannelBuilder {
    pub(super) fn push(&mut self, log_time: u64, message: &Value) {
        let row = self.log_time_ns.len();
        let mut cells = Vec::new();
        flatten("", message, &mut cells);
        for (name, cell) in cells {
            let column = self.fields.entry(name).or_default();
            column.resize(row, None);
            column.push(Some(cell));
        }
        self.log_time_ns.push(log_time);
    }

    pub(super) fn finish(self) -> ChannelData {
        let rows = self.log_time_ns.len();
        let names: Vec<String> = self.fields.keys().cloned().collect();
        let columns = self
            .fields
            .into_iter()
            .filter(|(name, cells)| !(hollow(cells) && has_fields(name, &names)))
            .map(|(name, mut cells)| {
                cells.resize(rows, None);
                (name, column(stack(cells)))
            })
            .collect();
        ChannelData {
            rows,
            log_time_ns: self.log_time_ns,
            columns,
        }
    }
}

fn join(prefix: &str, key: &str) -> String {
    match (prefix.is_empty(), key.is_empty()) {
        (true, _) => key.to_owned(),
        (_, true) => prefix.to_owned(),
        _ => format!("{prefix}.{key}"),
    }
}

/// The cells of `value` under `prefix` (see the module documentation).
fn flatten(prefix: &str, value: &Value, out: &mut Vec<(String, Cell)>) {
    match value {
        Value::Object(map) => {
            for (key, value) in map {
                flatten(&join(prefix, key), value, out);
            }
        }
        Value::Null => out.push((prefix.to_owned(), Cell::Null)),
        Value::Bool(b) => out.push((prefix.to_owned(), Cell::Number(f64::from(u8::from(*b))))),
        Value::Number(n) => out.push((prefix.to_owned(), Cell::Number(n.as_f64().unwrap_or(f64::NAN)))),
        Value::String(s) => out.push((prefix.to_owned(), Cell::Text(s.clone()))),
        Value::Array(items) => {
            // Each item's own cells, named relative to the array; then one stacked
            // cell per name, in the order names first appear.
            let mut names: Vec<String> = Vec::new();
            let mut per_item: Vec<BTreeMap<String, Cell>> = Vec::with_capacity(items.len());
            for item in items {
                let mut cells = Vec::new();
                flatten("", item, &mut cells);
                for (name, _) in &cells {
                    if !names.contains(name) {
                        names.push(name.clone());
                    }
                }
                per_item.push(cells.into_iter().collect());
            }
            if items.is_empty() {
                out.push((prefix.to_owned(), Cell::Empty));
                return;
            }
            for name in &names {
                let cells: Vec<Option<Cell>> = per_item.iter_mut().map(|cells| cells.remove(name)).collect();
                if hollow(&cells) && has_fields(name, &names) {
                    continue;
                }
                out.push((join(prefix, name), stack(cells)));
            }
        }
    }
}

/// True when no cell holds a value (only empty arrays, nulls or absences).
fn hollow(cells: &[Option<Cell>]) -> bool {
    cells.iter().flatten().all(|c| matches!(c, Cell::Null | Cell::Empty))
}

/// True when another of `names` is a field below `name` (an array of objects that
/// was empty in some items).
fn has_fields(name: &str, names: &[String]) -> bool {
    names.iter().any(|n| {
        n.len() > name.len() && n.starts_with(name) && {
            let rest = &n[name.len()..];
            name.is_empty() || rest.starts_with('.')
        }
    })
}

/// Cells of one field, one per item, as one cell with a leading dimension.
fn stack(cells: Vec<Option<Cell>>) -> Cell {
    let n = cells.len();
    if cells.iter().flatten().any(|c| *c == Cell::Empty) && hollow(&cells) {
        return Cell::Numbers {
            shape: vec![n, 0],
            values: Vec::new(),
        };
    }
    let present = || {
        cells
            .iter()
            .flatten()
            .filter(|c| !matches!(c, Cell::Null | Cell::Empty))
    };
    let numeric = |c: &Cell| matches!(c, Cell::Number(_));
    if present().all(numeric) {
        let values = cells
            .iter()
            .map(|c| match c {
                Some(Cell::Number(x)) => *x,
                _ => f64::NAN,
            })
            .collect();
        return Cell::Numbers { shape: vec![n], values };
    }
    if present().all(|c| matches!(c, Cell::Text(_))) {
        let values = cells
            .into_iter()
            .map(|c| match c {
                Some(Cell::Text(s)) => s,
                _ => String::new(),
            })
            .collect();
        return Cell::Texts { shape: vec![n], values };
    }
    let ndim = |c: &Cell| match c {
        Cell::Numbers { shape, .. } | Cell::Texts { shape, .. } => Some(shape.len()),
        _ => None,
    };
    let first = present().next().and_then(ndim);
    let same_ndim = |c: &Cell| ndim(c).is_some() && ndim(c) == first;
    if present().all(|c| matches!(c, Cell::Numbers { .. }) && same_ndim(c)) {
        let parts = cells.iter().map(|c| match c {
            Some(Cell::Numbers { shape, values }) => Some((shape.as_slice(), values.as_slice())),
            _ => None,
        });
        if let Some((shape, values)) = stack_arrays(parts, f64::NAN) {
            return Cell::Numbers { shape, values };
        }
    } else if present().all(|c| matches!(c, Cell::Texts { .. }) && same_ndim(c)) {
        let parts = cells.iter().map(|c| match c {
            Some(Cell::Texts { shape, values }) => Some((shape.as_slice(), values.as_slice())),
            _ => None,
        });
        if let Some((shape, values)) = stack_arrays(parts, String::new()) {
            return Cell::Texts { shape, values };
        }
    }
    values_of(cells)
}

/// Arrays of one dimension (`None`: absent), stacked along a new leading axis and
/// padded with `fill` to the smallest shape holding each; None when that padding
/// would be far more than they hold (see [`padding_is_sane`]).
fn stack_arrays<'c, T: Clone + 'c>(
    parts: impl Iterator<Item = Option<(&'c [usize], &'c [T])>> + Clone,
    fill: T,
) -> Option<(Vec<usize>, Vec<T>)> {
    let n = parts.clone().count();
    let inner = max_shape(parts.clone().flatten().map(|(shape, _)| shape));
    let held = parts.clone().flatten().map(|(_, values)| values.len()).sum();
    if !padding_is_sane(n, &inner, held) {
        return None;
    }
    let width: usize = inner.iter().product();
    let mut values = Vec::with_capacity(n * width);
    for part in parts {
        match part {
            Some((shape, v)) => pad_into(v, shape, &inner, fill.clone(), &mut values),
            None => values.extend(std::iter::repeat_n(fill.clone(), width)),
        }
    }
    Some(([vec![n], inner].concat(), values))
}

fn values_of(cells: Vec<Option<Cell>>) -> Cell {
    Cell::Value(Value::Array(
        cells.into_iter().map(|c| c.map_or(Value::Null, to_value)).collect(),
    ))
}

/// Whether padding `n` arrays to `inner` stays within a small multiple of what they
/// hold: arrays ragged in several dimensions at once (a damaged file, or a field no
/// fixed shape describes) would pad to the product of every maximum, so they are
/// kept as JSON values instead.
fn padding_is_sane(n: usize, inner: &[usize], held: usize) -> bool {
    let padded = inner.iter().try_fold(n, |acc, &d| acc.checked_mul(d));
    padded.is_some_and(|p| p <= 16 * (held + n) + 4096)
}

/// The smallest shape holding every one of `shapes` (all of one dimension).
fn max_shape<'a>(shapes: impl Iterator<Item = &'a [usize]>) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for shape in shapes {
        if out.is_empty() {
            out = shape.to_vec();
        }
        for (o, s) in out.iter_mut().zip(shape) {
            *o = (*o).max(*s);
        }
    }
    out
}

/// Appends `values` (row-major, `shape`) padded with `fill` to `target` (each
/// dimension at least as large).
fn pad_into<T: Clone>(values: &[T], shape: &[usize], target: &[usize], fill: T, out: &mut Vec<T>) {
    match (shape, target) {
        ([], []) => out.extend(values.first().cloned()),
        ([s, inner @ ..], [t, target_inner @ ..]) => {
            let block: usize = inner.iter().product();
            let target_block: usize = target_inner.iter().product();
            for i in 0..*s {
                pad_into(
                    &values[i * block..(i + 1) * block],
                    inner,
                    target_inner,
                    fill.clone(),
                    out,
                );
            }
            out.extend(std::iter::repeat_n(fill, (t - s) * target_block));
        }
        _ => unreachable!("pad_into: shapes of one dimension"),
    }
}

/// A cell back as JSON (for a column of mixed kinds).
fn to_value(cell: Cell) -> Value {
    fn number(x: f64) -> Value {
        serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
    }
    fn nest<T>(shape: &[usize], values: &[T], leaf: &impl Fn(&T) -> Value) -> Value {
        match shape {
            [] => values.first().map_or(Value::Null, leaf),
            [n, inner @ ..] => {
                let block: usize = inner.iter().product();
                Value::Array(
                    (0..*n)
                        .map(|i| nest(inner, &values[i * block..(i + 1) * block], leaf))
                        .collect(),
                )
            }
        }
    }
    match cell {
        Cell::Null => Value::Null,
        Cell::Empty => Value::Array(Vec::new()),
        Cell::Number(x) => number(x),
        Cell::Text(s) => Value::String(s),
        Cell::Numbers { shape, values } => nest(&shape, &values, &|x: &f64| number(*x)),
        Cell::Texts { shape, values } => nest(&shape, &values, &|s: &String| Value::String(s.clone())),
        Cell::Value(v) => v,
    }
}

/// A field's stacked cell (leading dimension: the messages) as a column.
fn column(cell: Cell) -> Column {
    match cell {
        Cell::Numbers { shape, values } if shape.len() == 1 => Column::Numbers(values),
        Cell::Numbers { shape, values } => Column::Arrays {
            shape: shape[1..].to_vec(),
            values,
        },
        Cell::Texts { shape, values } if shape.len() == 1 => Column::Texts(values),
        Cell::Texts { shape, values } => Column::TextArrays {
            shape: shape[1..].to_vec(),
            values,
        },
        Cell::Value(Value::Array(items)) => Column::Values(items),
        other => Column::Values(vec![to_value(other)]),
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn channel(messages: &[Value]) -> ChannelData {
        let mut b = ChannelBuilder::default();
        for (k, m) in messages.iter().enumerate() {
            b.push(k as u64, m);
        }
        b.finish()
    }

    #[test]
    fn scalars_texts_and_nested_objects_flatten_to_dotted_columns() {
        let c = channel(&[
            json!({"t": 0.5, "ok": true, "x": {"xd": 1}, "status": "solved"}),
            json!({"t": 1.5, "ok": false, "x": {"xd": null}, "status": "hold"}),
        ]);
        assert_eq!(c.rows, 2);
        assert_eq!(c.numbers("t").unwrap(), &[0.5, 1.5]);
        assert_eq!(c.numbers("ok").unwrap(), &[1.0, 0.0]);
        let xd = c.numbers("x.xd").unwrap();
        assert!(xd[0] == 1.0 && xd[1].is_nan());
        assert_eq!(c.columns["status"].texts().unwrap(), &["solved", "hold"]);
    }

    #[test]
    fn arrays_of_strings_stay_strings_and_ragged_arrays_pad_to_the_longest() {
        let c = channel(&[
            json!({"name": ["a", "b"], "p": [1.0, 2.0]}),
            json!({"name": ["a", "b", "c"], "p": [3.0, 4.0, 5.0]}),
        ]);
        let names = &c.columns["name"];
        assert_eq!(names.shape(), Some(&[3][..]));
        assert_eq!(names.text_row(0).unwrap(), &["a", "b", ""]);
        assert_eq!(names.text_row(1).unwrap(), &["a", "b", "c"]);
        let p = &c.columns["p"];
        assert_eq!(&p.row(1).unwrap(), &[3.0, 4.0, 5.0]);
        assert!(p.row(0).unwrap()[2].is_nan());
    }

    #[test]
    fn arrays_of_objects_become_one_array_column_per_field_with_their_names() {
        let tf = |x: f64| {
            json!({"transforms": [
                {"child_frame_id": "pelvis", "translation": {"x": x, "y": 0.0}},
                {"child_frame_id": "left_foot", "translation": {"x": x + 1.0, "y": 0.1}},
            ]})
        };
        let c = channel(&[tf(0.0), tf(2.0)]);
        let ids = &c.columns["transforms.child_frame_id"];
        assert_eq!(ids.text_row(1).unwrap(), &["pelvis", "left_foot"]);
        let x = &c.columns["transforms.translation.x"];
        assert_eq!(x.shape(), Some(&[2][..]));
        assert_eq!(x.row(1).unwrap(), &[2.0, 3.0]);
    }

    #[test]
    fn nested_tables_keep_every_level_and_optional_arrays_stay_arrays() {
        let c = channel(&[
            json!({"cop": null, "entities": [{"arrows": [{"l": 1.0}, {"l": 2.0}]}, {"arrows": []}]}),
            json!({"cop": [0.1, 0.2, 0.0], "entities": [{"arrows": [{"l": 3.0}]}]}),
        ]);
        let l = &c.columns["entities.arrows.l"];
        assert_eq!(l.shape(), Some(&[2, 2][..]));
        let row0 = l.row(0).unwrap();
        assert_eq!(&row0[..2], &[1.0, 2.0]);
        assert!(row0[2].is_nan() && row0[3].is_nan());
        let cop = &c.columns["cop"];
        assert!(cop.row(0).unwrap().iter().all(|x| x.is_nan()));
        assert_eq!(cop.row(1).unwrap(), &[0.1, 0.2, 0.0]);
    }

    #[test]
    fn arrays_ragged_in_every_dimension_stay_json_instead_of_padding_to_the_product() {
        // Padded, these would be 5 x 1000 x 1000; they hold 2,000 numbers.
        let wide = json!({"m": [vec![0.0; 1000]]});
        let tall = json!({"m": vec![vec![1.0]; 1000]});
        let c = channel(&[wide.clone(), tall, wide.clone(), wide.clone(), wide]);
        assert!(matches!(&c.columns["m"], Column::Values(v) if v.len() == 5));
    }

    #[test]
    fn a_field_of_changing_kind_keeps_its_json_values() {
        let c = channel(&[json!({"v": 1.0}), json!({"v": "one"}), json!({})]);
        assert_eq!(
            c.columns["v"],
            Column::Values(vec![json!(1.0), json!("one"), Value::Null])
        );
    }
}
