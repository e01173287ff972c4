//! The humanoid scenarios of DESIGN §11 and the pelvis push they may carry.
//!
//! | name | terrain | steps |
//! |---|---|---|
//! | `g1-stand` | flat | 0 (stands 4 s) |
//! | `g1-walk` | flat | 10 of 0.2 m, 0.6 s single and 0.2 s double support |
//! | `g1-walk-pitch5` | 5° ramp up along +x | 10 |
//! | `g1-walk-roll10` | 10° side slope rising along +y | 10 |
//!
//! A walk ends with a closing step beside the last foot and [`HumanoidScenario::rest`]
//! seconds of standing.

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector2;

/// A push on the pelvis: a constant horizontal force over an interval.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PelvisPush {
    /// Force magnitude, N (negative pushes the other way).
    pub force: f64,
    /// Start, s after the controller takes over.
    pub start: f64,
    pub duration: f64,
    /// Horizontal unit direction (x forward, y left).
    pub direction: [f64; 2],
}

impl PelvisPush {
    /// A sagittal (+x) or lateral (+y) push of `impulse` N·s over `duration`.
    pub fn impulse(impulse: f64, start: f64, duration: f64, lateral: bool) -> Self {
        Self {
            force: impulse / duration,
            start,
            duration,
            direction: if lateral { [0.0, 1.0] } else { [1.0, 0.0] },
        }
    }

    /// Force × duration, N·s.
    pub fn impulse_ns(&self) -> f64 {
        self.force * self.duration
    }

    /// The force vector, N.
    pub fn force_vector(&self) -> Vector2<f64> {
        Vector2::new(self.direction[0], self.direction[1]) * self.force
    }
}

impl FromStr for PelvisPush {
    type Err = String;
    /// `FORCE[N]:START:DURATION:DIRECTION`, e.g. `60N:2.6:0.1:x`; DIRECTION is `x`,
    /// `y`, `-x`, `-y` or an angle in degrees from +x (`45deg`).
    fn from_str(s: &str) -> Result<Self, String> {
        let usage = || format!("bad push `{s}`: expected FORCE[N]:START:DURATION:DIRECTION, e.g. 60N:2.6:0.1:x");
        let parts: Vec<&str> = s.split(':').map(str::trim).collect();
        let [force, start, duration, direction] = parts[..] else {
            return Err(usage());
        };
        let number = |t: &str| t.parse::<f64>().ok().filter(|x| x.is_finite());
        let force = number(force.trim_end_matches(['N', 'n'])).ok_or_else(usage)?;
        let start = number(start).filter(|x| *x >= 0.0).ok_or_else(usage)?;
        let duration = number(duration).filter(|x| *x > 0.0).ok_or_else(usage)?;
        let direction = match direction {
            "x" | "+x" => [1.0, 0.0],
            "-x" => [-1.0, 0.0],
            "y" | "+y" => [0.0, 1.0],
            "-y" => [0.0, -1.0],
            angle => {
                let deg = number(angle.trim_end_matches("deg")).ok_or_else(usage)?;
                let a = deg.to_radians();
                [a.cos(), a.sin()]
            }
        };
        Ok(Self {
            force,
            start,
            duration,
            direction,
        })
    }
}

impl fmt::Display for PelvisPush {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.0} N for {:.2} s at {:.2} s along ({:.2}, {:.2}) = {:.1} N·s",
            self.force,
            self.duration,
            self.start,
            self.direction[0],
            self.direction[1],
            self.impulse_ns()
        )
    }
}

/// One of DESIGN §11's scenarios, with an optional push.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HumanoidScenario {
    pub name: String,
    /// Terrain preset of the plant (`flat`, `pitch5`, `roll10`); the controller
    /// never sees it.
    pub terrain: String,
    /// Steps of `step_length` straight ahead (a closing step is added).
    pub steps: usize,
    pub step_length: f64,
    /// Standing time after the walk (or the whole run for 0 steps), s.
    pub rest: f64,
    pub push: Option<PelvisPush>,
}

impl HumanoidScenario {
    /// The scenario names.
    pub const NAMES: [&'static str; 4] = ["g1-stand", "g1-walk", "g1-walk-pitch5", "g1-walk-roll10"];

    /// A named scenario without a push.
    pub fn preset(name: &str) -> Option<Self> {
        let (terrain, steps, rest) = match name {
            "g1-stand" => ("flat", 0, 4.0),
            "g1-walk" => ("flat", 10, 1.5),
            "g1-walk-pitch5" => ("pitch5", 10, 1.5),
            "g1-walk-roll10" => ("roll10", 10, 1.5),
            _ => return None,
        };
        Some(Self {
            name: name.to_owned(),
            terrain: terrain.to_owned(),
            steps,
            step_length: 0.2,
            rest,
            push: None,
        })
    }

    /// The same scenario with a push.
    pub fn with_push(mut self, push: Option<PelvisPush>) -> Self {
        self.push = push;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pushes_parse_and_print() {
        let p: PelvisPush = "60N:2.6:0.1:x".parse().unwrap();
        assert_eq!(
            (p.force, p.start, p.duration, p.direction),
            (60.0, 2.6, 0.1, [1.0, 0.0])
        );
        assert!((p.impulse_ns() - 6.0).abs() < 1e-12);
        let q: PelvisPush = "-80:1:0.05:y".parse().unwrap();
        assert_eq!(q.force_vector(), Vector2::new(0.0, -80.0));
        let r: PelvisPush = "10N:0:0.1:90deg".parse().unwrap();
        assert!((r.direction[0]).abs() < 1e-12 && (r.direction[1] - 1.0).abs() < 1e-12);
        for bad in [
            "",
            "60N",
            "60N:2.6:0.1",
            "60N:-1:0.1:x",
            "60N:1:0:x",
            "abc:1:0.1:x",
            "60N:1:0.1:z",
        ] {
            assert!(bad.parse::<PelvisPush>().is_err(), "{bad}");
        }
        assert!(p.to_string().contains("6.0 N·s"));
    }

    #[test]
    fn every_named_scenario_exists() {
        for name in HumanoidScenario::NAMES {
            let s = HumanoidScenario::preset(name).unwrap();
            assert_eq!(s.name, name);
        }
        assert!(HumanoidScenario::preset("g1-fly").is_none());
    }
}
