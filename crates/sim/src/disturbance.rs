//! External pushes a_ext(t) on one axis (DESIGN §5), in m/s² along +axis.
//!
//! The plant holds a_ext constant over each 1 ms step (sampled at the step's
//! start), so pushes whose edges fall on the millisecond grid are integrated exactly.

use std::fmt;
use std::str::FromStr;

/// Edges closer than this to a sample instant count as reached (grid round-off).
const EDGE_TOL: f64 = 1e-9;

/// A push on one axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Disturbance {
    None,
    /// `accel` over [start, end).
    Constant {
        accel: f64,
        start: f64,
        end: f64,
    },
    /// `accel` over [start, start + duration).
    Impulse {
        start: f64,
        duration: f64,
        accel: f64,
    },
    /// A sampled profile held piecewise constant: `samples[i]` over
    /// [start + i dt, start + (i + 1) dt), zero outside.
    Profile {
        start: f64,
        dt: f64,
        samples: Vec<f64>,
    },
}

/// A push that cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DisturbanceError {
    #[error("`{name}` must be finite{positive}, got {value}", positive = if *.positive { " and > 0" } else { "" })]
    Bad {
        name: &'static str,
        value: f64,
        positive: bool,
    },
    #[error("profile sample {0} is not finite")]
    ProfileSample(usize),
    #[error("cannot parse push `{0}`: expected none, const:A, const:A:START:END or imp:START:DURATION:A")]
    Parse(String),
}

impl Disturbance {
    /// DESIGN §5's constant push: `accel` over the whole walk, [0, 10).
    pub fn constant(accel: f64) -> Self {
        Disturbance::Constant {
            accel,
            start: 0.0,
            end: 10.0,
        }
    }

    /// DESIGN §5's impulse: `accel` for 50 ms from `start`.
    pub fn impulse(start: f64, accel: f64) -> Self {
        Disturbance::Impulse {
            start,
            duration: 0.05,
            accel,
        }
    }

    /// a_ext at time t.
    pub fn accel_at(&self, t: f64) -> f64 {
        let within = |start: f64, end: f64| t >= start - EDGE_TOL && t < end - EDGE_TOL;
        match self {
            Disturbance::None => 0.0,
            Disturbance::Constant { accel, start, end } => {
                if within(*start, *end) {
                    *accel
                } else {
                    0.0
                }
            }
            Disturbance::Impulse { start, duration, accel } => {
                if within(*start, start + duration) {
                    *accel
                } else {
                    0.0
                }
            }
            Disturbance::Profile { start, dt, samples } => {
                let i = ((t - start + EDGE_TOL) / dt).floor();
                if i >= 0.0 && (i as usize) < samples.len() {
                    samples[i as usize]
                } else {
                    0.0
                }
            }
        }
    }

    /// The same shape with its magnitude set to `accel` (profiles are rescaled so
    /// their largest |sample| is `accel`).
    pub fn with_magnitude(&self, accel: f64) -> Self {
        match self {
            Disturbance::None => Disturbance::None,
            Disturbance::Constant { start, end, .. } => Disturbance::Constant {
                accel,
                start: *start,
                end: *end,
            },
            Disturbance::Impulse { start, duration, .. } => Disturbance::Impulse {
                start: *start,
                duration: *duration,
                accel,
            },
            Disturbance::Profile { start, dt, samples } => {
                let peak = samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let scale = if peak > 0.0 { accel / peak } else { 0.0 };
                Disturbance::Profile {
                    start: *start,
                    dt: *dt,
                    samples: samples.iter().map(|v| v * scale).collect(),
                }
            }
        }
    }

    /// Checks that every number is finite (and durations positive).
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        let finite = |name, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(DisturbanceError::Bad {
                    name,
                    value,
                    positive: false,
                })
            }
        };
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(DisturbanceError::Bad {
                    name,
                    value,
                    positive: true,
                })
            }
        };
        match self {
            Disturbance::None => Ok(()),
            Disturbance::Constant { accel, start, end } => {
                finite("accel", *accel)?;
                finite("start", *start)?;
                finite("end", *end)
            }
            Disturbance::Impulse { start, duration, accel } => {
                finite("accel", *accel)?;
                finite("start", *start)?;
                positive("duration", *duration)
            }
            Disturbance::Profile { start, dt, samples } => {
                finite("start", *start)?;
                positive("dt", *dt)?;
                match samples.iter().position(|v| !v.is_finite()) {
                    Some(i) => Err(DisturbanceError::ProfileSample(i)),
                    None => Ok(()),
                }
            }
        }
    }
}

impl FromStr for Disturbance {
    type Err = DisturbanceError;

    /// `none`, `const:A` (over [0, 10)), `const:A:START:END`, `imp:START:DURATION:A`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || DisturbanceError::Parse(s.to_string());
        let parts: Vec<&str> = s.split(':').collect();
        let nums = parts[1..]
            .iter()
            .map(|p| p.trim().parse::<f64>().map_err(|_| bad()))
            .collect::<Result<Vec<_>, _>>()?;
        let d = match (parts[0].trim(), nums.as_slice()) {
            ("none", []) => Disturbance::None,
            ("const", [a]) => Disturbance::constant(*a),
            ("const", [a, start, end]) => Disturbance::Constant {
                accel: *a,
                start: *start,
                end: *end,
            },
            ("imp", [start, duration, a]) => Disturbance::Impulse {
                start: *start,
                duration: *duration,
                accel: *a,
            },
            _ => return Err(bad()),
        };
        d.validate()?;
        Ok(d)
    }
}

impl fmt::Display for Disturbance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Disturbance::None => write!(f, "none"),
            Disturbance::Constant { accel, start, end } => write!(f, "const:{accel}:{start}:{end}"),
            Disturbance::Impulse { start, duration, accel } => write!(f, "imp:{start}:{duration}:{accel}"),
            Disturbance::Profile { start, dt, samples } => {
                write!(f, "profile({} samples from {start} s every {dt} s)", samples.len())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_and_edges() {
        let imp = Disturbance::impulse(2.4, 1.0);
        // Sampled on the 1 ms grid as the plant does: exactly 50 samples are on.
        let on = (0..10_000).filter(|i| imp.accel_at(*i as f64 * 1e-3) != 0.0).count();
        assert_eq!(on, 50);
        assert_eq!(imp.accel_at(2.399_999_999_99), 1.0); // round-off below the edge
        assert_eq!(imp.accel_at(2.45), 0.0);
        let c = Disturbance::constant(0.15);
        assert_eq!(c.accel_at(0.0), 0.15);
        assert_eq!(c.accel_at(10.0), 0.0);
        let p = Disturbance::Profile {
            start: 1.0,
            dt: 0.1,
            samples: vec![1.0, -2.0],
        };
        assert_eq!(p.accel_at(0.99), 0.0);
        assert_eq!(p.accel_at(1.05), 1.0);
        assert_eq!(p.accel_at(1.1), -2.0);
        assert_eq!(p.accel_at(1.2), 0.0);
        assert_eq!(p.with_magnitude(1.0).accel_at(1.15), -1.0);
        assert_eq!(imp.with_magnitude(0.3).accel_at(2.42), 0.3);
    }

    #[test]
    fn parsing_round_trips_and_rejects_nonsense() {
        for s in ["none", "const:0.15:0:10", "imp:2.6:0.05:1"] {
            let d: Disturbance = s.parse().unwrap();
            assert_eq!(d.to_string(), s);
        }
        assert_eq!(
            "const:0.15".parse::<Disturbance>().unwrap(),
            Disturbance::constant(0.15)
        );
        for bad in ["", "const", "imp:1:2", "push:1", "const:x", "imp:2.6:0:1", "const:nan"] {
            assert!(bad.parse::<Disturbance>().is_err(), "{bad}");
        }
    }
}
