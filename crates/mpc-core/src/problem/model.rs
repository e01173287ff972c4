//! The six state-space formulations of DESIGN §2 and their output rows.
//!
//! Every formulation describes one horizontal axis of the linear inverted pendulum
//! xdd = w² (x − p); they differ in what is a state, what is the input and how the
//! model is discretised. Continuous matrices live here; `discretize` turns them into
//! (Ad, Bd).

use std::fmt;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::ModelError;
use crate::problem::params::Params;

/// A state-space formulation of the LIPM (DESIGN §2 table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Formulation {
    /// [x, xd], input p, exact ZOH.
    #[cfg_attr(feature = "clap", value(name = "A"))]
    A,
    /// [x, xd], input p, forward Euler.
    #[cfg_attr(feature = "clap", value(name = "B"))]
    B,
    /// [x, xd, p], input pd (COP rate).
    #[cfg_attr(feature = "clap", value(name = "C"))]
    C,
    /// [x, xd, xdd, p], input pd; xdd driven through d/dt xdd = w² (xd − pd).
    #[cfg_attr(feature = "clap", value(name = "D'", aliases = ["DP", "D_PRIME", "DPRIME"]))]
    DPrime,
    /// [x, xd, xdd, p], input jerk; the proposed formulation, p an independent state.
    #[cfg_attr(feature = "clap", value(name = "D"))]
    D,
    /// [x, xd, xdd], input jerk: the cart-table model (triple integrator).
    #[cfg_attr(feature = "clap", value(name = "E"))]
    E,
}

impl Formulation {
    /// Every formulation in the order of the paper's tables.
    pub const ALL: [Formulation; 6] = [
        Formulation::A,
        Formulation::B,
        Formulation::C,
        Formulation::DPrime,
        Formulation::D,
        Formulation::E,
    ];

    /// The paper's name: "A", "B", "C", "D'", "D", "E".
    pub fn label(self) -> &'static str {
        match self {
            Formulation::A => "A",
            Formulation::B => "B",
            Formulation::C => "C",
            Formulation::DPrime => "D'",
            Formulation::D => "D",
            Formulation::E => "E",
        }
    }

    /// Number of states nx.
    pub fn state_dim(self) -> usize {
        match self {
            Formulation::A | Formulation::B => 2,
            Formulation::C | Formulation::E => 3,
            Formulation::DPrime | Formulation::D => 4,
        }
    }

    /// Names of the state components, in order.
    pub fn state_names(self) -> &'static [&'static str] {
        match self {
            Formulation::A | Formulation::B => &["x", "xd"],
            Formulation::C => &["x", "xd", "p"],
            Formulation::DPrime | Formulation::D => &["x", "xd", "xdd", "p"],
            Formulation::E => &["x", "xd", "xdd"],
        }
    }

    /// Name of the scalar input.
    pub fn input_name(self) -> &'static str {
        match self {
            Formulation::A | Formulation::B => "p",
            Formulation::C | Formulation::DPrime => "pd",
            Formulation::D | Formulation::E => "xddd",
        }
    }

    /// Index of the COP in the state, where the COP is a state.
    pub fn cop_state_index(self) -> Option<usize> {
        match self {
            Formulation::C => Some(2),
            Formulation::DPrime | Formulation::D => Some(3),
            Formulation::A | Formulation::B | Formulation::E => None,
        }
    }

    /// Whether the discretisation is forward Euler (only B) rather than exact ZOH.
    pub fn uses_euler(self) -> bool {
        self == Formulation::B
    }

    /// Continuous-time (A, B) of DESIGN §2.
    pub fn continuous(self, params: &Params) -> (DMatrix<f64>, DVector<f64>) {
        let w2 = params.omega().powi(2);
        let k = params.zc_over_g();
        let nx = self.state_dim();
        let mut a = DMatrix::zeros(nx, nx);
        let mut b = DVector::zeros(nx);
        // Every formulation starts with d/dt x = xd.
        a[(0, 1)] = 1.0;
        match self {
            Formulation::A | Formulation::B => {
                // xdd = w² (x − p), p the input.
                a[(1, 0)] = w2;
                b[1] = -w2;
            }
            Formulation::C => {
                // xdd = w² (x − p), d/dt p = pd.
                a[(1, 0)] = w2;
                a[(1, 2)] = -w2;
                b[2] = 1.0;
            }
            Formulation::DPrime => {
                // d/dt xd = xdd, d/dt xdd = w² (xd − pd), d/dt p = pd.
                a[(1, 2)] = 1.0;
                a[(2, 1)] = w2;
                b[2] = -w2;
                b[3] = 1.0;
            }
            Formulation::D => {
                // d/dt xd = xdd, d/dt xdd = xddd, d/dt p = xd − (zc/g) xddd.
                a[(1, 2)] = 1.0;
                a[(3, 1)] = 1.0;
                b[2] = 1.0;
                b[3] = -k;
            }
            Formulation::E => {
                // Triple integrator.
                a[(1, 2)] = 1.0;
                b[2] = 1.0;
            }
        }
        (a, b)
    }

    /// The row Cd with y = Cd x for an output (DESIGN §2 "Outputs").
    ///
    /// A and B have no COP output: their COP is the input itself.
    pub fn output_row(self, output: Output, params: &Params) -> Result<RowDVector<f64>, ModelError> {
        let nx = self.state_dim();
        let mut c = RowDVector::zeros(nx);
        match output {
            Output::Cop => match (self, self.cop_state_index()) {
                (_, Some(i)) => c[i] = 1.0,
                (Formulation::E, None) => {
                    c[0] = 1.0;
                    c[2] = -params.zc_over_g();
                }
                _ => {
                    return Err(ModelError::OutputUnavailable {
                        formulation: self,
                        output,
                    })
                }
            },
            Output::Cp => {
                c[0] = 1.0;
                c[1] = 1.0 / params.omega();
            }
            Output::ComVelocity => c[1] = 1.0,
        }
        Ok(c)
    }
}

impl fmt::Display for Formulation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// Error for a string that names no formulation or output.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} `{given}` (expected one of {expected})")]
pub struct ParseError {
    kind: &'static str,
    given: String,
    expected: &'static str,
}

impl FromStr for Formulation {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_uppercase().as_str() {
            "A" => Ok(Formulation::A),
            "B" => Ok(Formulation::B),
            "C" => Ok(Formulation::C),
            "D'" | "DP" | "D_PRIME" | "DPRIME" => Ok(Formulation::DPrime),
            "D" => Ok(Formulation::D),
            "E" => Ok(Formulation::E),
            _ => Err(ParseError {
                kind: "formulation",
                given: s.to_owned(),
                expected: "A, B, C, D', D, E",
            }),
        }
    }
}

/// A scalar output of the model (DESIGN §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Output {
    /// Centre of pressure (ZMP) p.
    #[cfg_attr(feature = "clap", value(name = "cop", alias = "zmp"))]
    Cop,
    /// Capture point x + xd / w.
    #[cfg_attr(feature = "clap", value(name = "cp", alias = "capture_point"))]
    Cp,
    /// COM velocity xd.
    #[cfg_attr(feature = "clap", value(name = "com_velocity", aliases = ["velocity", "xd"]))]
    ComVelocity,
}

impl Output {
    /// Lower-case name used in tables and JSON: "cop", "cp", "com_velocity".
    pub fn label(self) -> &'static str {
        match self {
            Output::Cop => "cop",
            Output::Cp => "cp",
            Output::ComVelocity => "com_velocity",
        }
    }
}

impl fmt::Display for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

impl FromStr for Output {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "cop" | "zmp" => Ok(Output::Cop),
            "cp" | "capture_point" => Ok(Output::Cp),
            "com_velocity" | "velocity" | "xd" => Ok(Output::ComVelocity),
            _ => Err(ParseError {
                kind: "output",
                given: s.to_owned(),
                expected: "cop, cp, com_velocity",
            }),
        }
    }
}

/// The (formulation, output) rows of the paper's Table II, in its order.
pub const STUDY_ROWS: [(Formulation, Output); 10] = [
    (Formulation::A, Output::Cp),
    (Formulation::B, Output::Cp),
    (Formulation::C, Output::Cp),
    (Formulation::C, Output::Cop),
    (Formulation::DPrime, Output::Cp),
    (Formulation::DPrime, Output::Cop),
    (Formulation::D, Output::Cp),
    (Formulation::D, Output::Cop),
    (Formulation::E, Output::Cp),
    (Formulation::E, Output::Cop),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for f in Formulation::ALL {
            assert_eq!(f.label().parse::<Formulation>().unwrap(), f);
            assert_eq!(f.state_names().len(), f.state_dim());
        }
        for o in [Output::Cop, Output::Cp, Output::ComVelocity] {
            assert_eq!(o.label().parse::<Output>().unwrap(), o);
        }
        assert!("F".parse::<Formulation>().is_err());
    }

    #[test]
    fn a_and_b_share_continuous_matrices() {
        let p = Params::default();
        assert_eq!(Formulation::A.continuous(&p), Formulation::B.continuous(&p));
    }

    #[test]
    fn cop_output_only_where_defined() {
        let p = Params::default();
        for f in [Formulation::A, Formulation::B] {
            assert!(matches!(
                f.output_row(Output::Cop, &p),
                Err(ModelError::OutputUnavailable { .. })
            ));
        }
        let e = Formulation::E.output_row(Output::Cop, &p).unwrap();
        assert_eq!(e[0], 1.0);
        assert!((e[2] + 1.05 / 9.81).abs() < 1e-16);
    }

    /// The LIPM invariant xdd = w² (x − p) is conserved by D and D' for any input,
    /// which is what makes them the same physical model as C: d/dt of the residual
    /// r = xdd − w² (x − p) is (A_row3 − w² (A_row1 − A_row4)) x + (...) u = 0.
    #[test]
    fn d_and_d_prime_conserve_the_lipm_invariant() {
        let p = Params::default();
        let w2 = p.omega().powi(2);
        let residual = RowDVector::from_row_slice(&[-w2, 0.0, 1.0, w2]);
        for f in [Formulation::D, Formulation::DPrime] {
            let (a, b) = f.continuous(&p);
            let ra = &residual * &a;
            let rb = (&residual * &b)[0];
            assert!(ra.amax() < 1e-12, "{f}: state part {ra}");
            assert!(rb.abs() < 1e-12, "{f}: input part {rb}");
        }
    }
}
