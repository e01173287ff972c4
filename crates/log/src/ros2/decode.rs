//! Reading ROS 2 bags back: a `ros2msg` schema parsed into field lists, and CDR
//! messages decoded by it into JSON values (so [`read_log`](crate::read_log) flattens
//! them into columns like any other channel). Any ROS 2 message decodes, not only
//! the ones poise writes: primitives, strings, nested types, sequences, fixed and
//! bounded arrays.

use std::collections::HashMap;

use serde_json::{Map, Number, Value};

/// A parsed `ros2msg` schema: the main type's fields and those of every type it uses.
#[derive(Debug, Clone)]
pub(crate) struct Schema {
    main: String,
    types: HashMap<String, Vec<Field>>,
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    kind: Kind,
    array: Array,
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Primitive(Primitive),
    /// A nested message, by its `package/Type` name.
    Message(String),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Primitive {
    Bool,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    String,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Array {
    None,
    Fixed(usize),
    /// Unbounded or bounded (`[<=N]`): a `u32` count first.
    Sequence,
}

/// The most elements a sequence may claim: a damaged count must not allocate wildly.
const MAX_SEQUENCE: usize = 1 << 24;

impl Schema {
    /// Parses `definition` (the main type's text, then `MSG: package/Type` sections
    /// after `===` lines) of the type `name` (`package/msg/Type` or `package/Type`).
    pub(crate) fn parse(name: &str, definition: &str) -> Result<Self, String> {
        let main = canonical(name, "");
        let mut types = HashMap::new();
        let mut current = main.clone();
        let mut fields = Vec::new();
        for line in definition.lines() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.starts_with("===") {
                types.insert(std::mem::take(&mut current), std::mem::take(&mut fields));
                continue;
            }
            if let Some(name) = line.strip_prefix("MSG:") {
                current = canonical(name.trim(), "");
                continue;
            }
            if line.is_empty() {
                continue;
            }
            let mut words = line.split_whitespace();
            let (Some(ty), Some(field)) = (words.next(), words.next()) else {
                return Err(format!("`{line}` is not `type name`"));
            };
            // A constant (`int32 ARROW=0`) is no field.
            if field.contains('=') || words.clone().next().is_some_and(|w| w.starts_with('=')) {
                continue;
            }
            let package = current.split('/').next().unwrap_or("");
            fields.push(parse_field(ty, field, package)?);
        }
        types.insert(current, fields);
        let schema = Self { main, types };
        schema.check(&schema.main, 0)?;
        Ok(schema)
    }

    /// Every nested type is defined, and nesting is finite.
    fn check(&self, ty: &str, depth: usize) -> Result<(), String> {
        if depth > 32 {
            return Err(format!("`{ty}` nests more than 32 levels (a cycle?)"));
        }
        let fields = self
            .types
            .get(ty)
            .ok_or_else(|| format!("type `{ty}` is not defined"))?;
        for f in fields {
            if let Kind::Message(inner) = &f.kind {
                self.check(inner, depth + 1)?;
            }
        }
        Ok(())
    }

    /// Decodes one CDR message (encapsulation header included).
    pub(crate) fn decode(&self, bytes: &[u8]) -> Result<Value, String> {
        let (header, body) = bytes.split_at_checked(4).ok_or("shorter than the CDR header")?;
        let little = match header[..2] {
            [0x00, 0x01] | [0x00, 0x03] => true,
            [0x00, 0x00] | [0x00, 0x02] => false,
            _ => return Err(format!("unknown CDR encapsulation {:02x}{:02x}", header[0], header[1])),
        };
        let mut r = Reader { body, at: 0, little };
        self.message(&self.main, &mut r)
    }

    fn message(&self, ty: &str, r: &mut Reader<'_>) -> Result<Value, String> {
        let mut out = Map::new();
        for f in &self.types[ty] {
            let value = match f.array {
                Array::None => self.value(&f.kind, r)?,
                Array::Fixed(n) => Value::Array((0..n).map(|_| self.value(&f.kind, r)).collect::<Result<_, _>>()?),
                Array::Sequence => {
                    let n = r.u32()? as usize;
                    if n > MAX_SEQUENCE || n > r.left() {
                        return Err(format!("{}: a sequence of {n} elements in {} bytes", f.name, r.left()));
                    }
                    Value::Array((0..n).map(|_| self.value(&f.kind, r)).collect::<Result<_, _>>()?)
                }
            };
            out.insert(f.name.clone(), value);
        }
        Ok(Value::Object(out))
    }

    fn value(&self, kind: &Kind, r: &mut Reader<'_>) -> Result<Value, String> {
        use Primitive as P;
        let number = |x: f64| Number::from_f64(x).map_or(Value::Null, Value::Number);
        Ok(match kind {
            Kind::Message(ty) => self.message(ty, r)?,
            Kind::Primitive(p) => match p {
                P::Bool => Value::Bool(r.take(1, 1)?[0] != 0),
                P::I8 => Value::from(r.take(1, 1)?[0] as i8),
                P::U8 => Value::from(r.take(1, 1)?[0]),
                P::I16 => Value::from(i16::from_le_bytes(r.fixed::<2>()?)),
                P::U16 => Value::from(u16::from_le_bytes(r.fixed::<2>()?)),
                P::I32 => Value::from(i32::from_le_bytes(r.fixed::<4>()?)),
                P::U32 => Value::from(r.u32()?),
                P::I64 => Value::from(i64::from_le_bytes(r.fixed::<8>()?)),
                P::U64 => Value::from(u64::from_le_bytes(r.fixed::<8>()?)),
                P::F32 => number(f64::from(f32::from_le_bytes(r.fixed::<4>()?))),
                P::F64 => number(f64::from_le_bytes(r.fixed::<8>()?)),
                P::String => {
                    let n = r.u32()? as usize;
                    let bytes = r.take(n, 1)?;
                    let text = bytes.strip_suffix(&[0]).unwrap_or(bytes);
                    Value::String(String::from_utf8_lossy(text).into_owned())
                }
            },
        })
    }
}

/// `package/msg/Type` or `package/Type` as `package/Type`; a bare `Type` in
/// `package` (and `Header` as `std_msgs/Header`, as ROS resolves it).
fn canonical(name: &str, package: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        [pkg, ty] => format!("{pkg}/{ty}"),
        ["Header"] => "std_msgs/Header".to_owned(),
        [ty] => format!("{package}/{ty}"),
        _ => name.to_owned(),
    }
}

fn parse_field(ty: &str, name: &str, package: &str) -> Result<Field, String> {
    let (base, array) = match ty.split_once('[') {
        None => (ty, Array::None),
        Some((base, rest)) => {
            let inside = rest
                .strip_suffix(']')
                .ok_or_else(|| format!("`{ty}`: unclosed array"))?;
            let array = if inside.is_empty() || inside.starts_with("<=") {
                Array::Sequence
            } else {
                let n: usize = inside.parse().map_err(|_| format!("`{ty}`: bad array size"))?;
                if n > MAX_SEQUENCE {
                    return Err(format!("`{ty}`: array too large"));
                }
                Array::Fixed(n)
            };
            (base, array)
        }
    };
    // A bounded string (`string<=10`) reads as a string.
    let base = base.split("<=").next().unwrap_or(base);
    use Primitive as P;
    let primitive = match base {
        "bool" => Some(P::Bool),
        "int8" => Some(P::I8),
        "uint8" | "byte" | "char" => Some(P::U8),
        "int16" => Some(P::I16),
        "uint16" => Some(P::U16),
        "int32" => Some(P::I32),
        "uint32" => Some(P::U32),
        "int64" => Some(P::I64),
        "uint64" => Some(P::U64),
        "float32" => Some(P::F32),
        "float64" => Some(P::F64),
        "string" | "wstring" => Some(P::String),
        _ => None,
    };
    let kind = match primitive {
        Some(p) => Kind::Primitive(p),
        None => Kind::Message(canonical(base, package)),
    };
    Ok(Field {
        name: name.to_owned(),
        kind,
        array,
    })
}

/// A cursor over a CDR body; alignment counts from the body's start.
struct Reader<'a> {
    body: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> Reader<'a> {
    fn left(&self) -> usize {
        self.body.len().saturating_sub(self.at)
    }

    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], String> {
        self.at = self.at.div_ceil(align) * align;
        let end = self.at.checked_add(n).filter(|&e| e <= self.body.len());
        let end = end.ok_or_else(|| format!("the message ends at byte {}, {n} more wanted", self.body.len()))?;
        let out = &self.body[self.at..end];
        self.at = end;
        Ok(out)
    }

    /// `N` bytes aligned to `N`, as little-endian bytes whatever the message's order.
    fn fixed<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut b: [u8; N] = self.take(N, N)?.try_into().map_err(|_| "short read".to_owned())?;
        if !self.little {
            b.reverse();
        }
        Ok(b)
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.fixed::<4>()?))
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::ros2::cdr::Cdr;
    use crate::ros2::msgs;

    #[test]
    fn what_the_writer_encodes_the_reader_decodes_by_the_schema() {
        let t = msgs::joint_state_type();
        let schema = Schema::parse(t.name, &t.definition).unwrap();
        let mut buf = Vec::new();
        let w = &mut Cdr::new(&mut buf);
        msgs::header(w, 1_500_000_007, "base");
        w.len(2).string("a").string("bc");
        w.f64s(&[1.0, -2.5]).f64s(&[]).f64s(&[3.0, 4.0]);
        assert_eq!(
            schema.decode(&buf).unwrap(),
            json!({
                "header": { "stamp": { "sec": 1, "nanosec": 500_000_007 }, "frame_id": "base" },
                "name": ["a", "bc"], "position": [1.0, -2.5], "velocity": [], "effort": [3.0, 4.0],
            })
        );
    }

    #[test]
    fn constants_defaults_fixed_arrays_and_bare_type_names_parse() {
        let def = "int32 KIND=2\nfloat64[2] xy 0\nPoint p\n===\nMSG: geometry_msgs/Point\nfloat64 x\n";
        let schema = Schema::parse("geometry_msgs/msg/Thing", def).unwrap();
        let mut buf = Vec::new();
        Cdr::new(&mut buf).f64(1.0).f64(2.0).f64(3.0);
        assert_eq!(
            schema.decode(&buf).unwrap(),
            json!({ "xy": [1.0, 2.0], "p": { "x": 3.0 } })
        );
    }

    #[test]
    fn a_damaged_message_or_schema_is_an_error_not_a_panic() {
        let t = msgs::marker_array_type();
        let schema = Schema::parse(t.name, &t.definition).unwrap();
        assert!(schema.decode(&[0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f]).is_err());
        assert!(schema.decode(&[0, 1]).is_err());
        assert!(Schema::parse("a/B", "c/D d\n").is_err());
        assert!(Schema::parse("a/B", "a/B again\n").is_err());
    }
}
