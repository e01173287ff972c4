//! The five signal groups, their JSON messages and JSON schemas.
//!
//! A message is `{"t": 1.23, "x": {...}, "y": {...}}`: the tick time and one object
//! per live axis, keyed by the axis name. JSON numbers carry f64 exactly (serde_json
//! prints the shortest representation that parses back to the same bits); non-finite
//! values are written as `null`, which [`read_log`](super::read_log) reads as NaN.

use serde::ser::{Serialize, SerializeMap, Serializer};
use serde_json::{json, Value};

use super::sample::{AxisSample, LogSample};

/// A signal group: one MCAP channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Group {
    /// x, xd, xdd, p, cp.
    State,
    /// pref, cp_ref, pmin, pmax.
    Reference,
    /// u0, COP rates, next COP and the predicted COP over the horizon.
    Command,
    /// Status, command source, iterations, solve time, primal residual.
    Solver,
    /// The external acceleration.
    Disturbance,
}

/// Every group, in channel order.
pub const GROUPS: [Group; 5] = [
    Group::State,
    Group::Reference,
    Group::Command,
    Group::Solver,
    Group::Disturbance,
];

const NUMBER: &str = "number";
const STRING: &str = "string";
const INTEGER: &str = "integer";
const NUMBERS: &str = "array";

impl Group {
    /// The MCAP topic.
    pub fn topic(self) -> &'static str {
        match self {
            Group::State => "/state",
            Group::Reference => "/reference",
            Group::Command => "/command",
            Group::Solver => "/solver",
            Group::Disturbance => "/disturbance",
        }
    }

    /// The schema name.
    pub fn schema_name(self) -> &'static str {
        match self {
            Group::State => "poise.State",
            Group::Reference => "poise.Reference",
            Group::Command => "poise.Command",
            Group::Solver => "poise.Solver",
            Group::Disturbance => "poise.Disturbance",
        }
    }

    /// Per-axis fields and their JSON types.
    fn fields(self) -> &'static [(&'static str, &'static str)] {
        match self {
            Group::State => &[
                ("x", NUMBER),
                ("xd", NUMBER),
                ("xdd", NUMBER),
                ("p", NUMBER),
                ("cp", NUMBER),
            ],
            Group::Reference => &[("pref", NUMBER), ("cp_ref", NUMBER), ("pmin", NUMBER), ("pmax", NUMBER)],
            Group::Command => &[
                ("u0", NUMBER),
                ("cop_rate_cmd", NUMBER),
                ("cop_rate_applied", NUMBER),
                ("next_cop", NUMBER),
                ("predicted_cop", NUMBERS),
            ],
            Group::Solver => &[
                ("status", STRING),
                ("source", STRING),
                ("iterations", INTEGER),
                ("solve_time_us", NUMBER),
                ("primal_residual", NUMBER),
            ],
            Group::Disturbance => &[("a_ext", NUMBER)],
        }
    }

    /// The JSON schema (draft 2020-12) of this group's messages for the given axes.
    pub fn schema(self, axis_names: &[String]) -> Value {
        let number = json!({ "type": ["number", "null"] });
        let mut axis_props = serde_json::Map::new();
        for &(name, kind) in self.fields() {
            let prop = match kind {
                NUMBERS => json!({ "type": "array", "items": number }),
                NUMBER => number.clone(),
                other => json!({ "type": other }),
            };
            axis_props.insert(name.to_owned(), prop);
        }
        let axis = json!({ "type": "object", "properties": axis_props });
        let mut props = serde_json::Map::new();
        props.insert(
            "t".to_owned(),
            json!({ "type": "number", "description": "tick time, s" }),
        );
        for name in axis_names {
            props.insert(name.clone(), axis.clone());
        }
        json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": self.schema_name(),
            "type": "object",
            "properties": props,
        })
    }
}

/// Serialises one group of one sample into `buf` (cleared first).
pub(crate) fn encode(
    buf: &mut Vec<u8>,
    group: Group,
    sample: &LogSample,
    axis_names: &[String],
) -> Result<(), serde_json::Error> {
    buf.clear();
    serde_json::to_writer(
        &mut *buf,
        &Message {
            group,
            sample,
            axis_names,
        },
    )
}

struct Message<'a> {
    group: Group,
    sample: &'a LogSample,
    axis_names: &'a [String],
}

impl Serialize for Message<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let axes = self.sample.live_axes();
        let mut map = serializer.serialize_map(Some(1 + axes.len()))?;
        map.serialize_entry("t", &self.sample.t)?;
        for (name, axis) in self.axis_names.iter().zip(axes) {
            map.serialize_entry(
                name,
                &AxisMessage {
                    group: self.group,
                    axis,
                },
            )?;
        }
        map.end()
    }
}

struct AxisMessage<'a> {
    group: Group,
    axis: &'a AxisSample,
}

impl Serialize for AxisMessage<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let a = self.axis;
        let fields = self.group.fields();
        let mut map = serializer.serialize_map(Some(fields.len()))?;
        match self.group {
            Group::State => {
                map.serialize_entry("x", &a.x)?;
                map.serialize_entry("xd", &a.xd)?;
                map.serialize_entry("xdd", &a.xdd)?;
                map.serialize_entry("p", &a.p)?;
                map.serialize_entry("cp", &a.cp)?;
            }
            Group::Reference => {
                map.serialize_entry("pref", &a.pref)?;
                map.serialize_entry("cp_ref", &a.cp_ref)?;
                map.serialize_entry("pmin", &a.pmin)?;
                map.serialize_entry("pmax", &a.pmax)?;
            }
            Group::Command => {
                map.serialize_entry("u0", &a.u0)?;
                map.serialize_entry("cop_rate_cmd", &a.cop_rate_cmd)?;
                map.serialize_entry("cop_rate_applied", &a.cop_rate_applied)?;
                map.serialize_entry("next_cop", &a.next_cop)?;
                map.serialize_entry("predicted_cop", &a.predicted_cop)?;
            }
            Group::Solver => {
                map.serialize_entry("status", a.status)?;
                map.serialize_entry("source", a.source)?;
                map.serialize_entry("iterations", &a.iterations)?;
                map.serialize_entry("solve_time_us", &a.solve_time_us)?;
                map.serialize_entry("primal_residual", &a.primal_residual)?;
            }
            Group::Disturbance => {
                map.serialize_entry("a_ext", &a.a_ext)?;
            }
        }
        map.end()
    }
}

/// MCAP time (ns) of a tick time in seconds; negative or non-finite times map to 0.
pub(crate) fn time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        // Saturates at u64::MAX, ~584 years.
        (t * 1e9).round() as u64
    } else {
        0
    }
}
