//! The controller variants the benchmark compares (DESIGN §5) and how their QPs
//! are posed.

use std::fmt;
use std::str::FromStr;

use poise_mpc_core::{BackendKind, ConstraintSet, Formulation, ParseError};

/// A formulation with its command rule. Every formulation commands as DESIGN §5
/// says; `EClip` is E with its ZMP constraints replaced by clipping the commanded
/// COP into the SP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scheme {
    Formulation(Formulation),
    EClip,
}

impl Scheme {
    /// The paper's Table III rows.
    pub const TABLE_III: [Scheme; 4] = [
        Scheme::Formulation(Formulation::C),
        Scheme::Formulation(Formulation::D),
        Scheme::Formulation(Formulation::E),
        Scheme::EClip,
    ];

    pub fn formulation(self) -> Formulation {
        match self {
            Scheme::Formulation(f) => f,
            Scheme::EClip => Formulation::E,
        }
    }

    /// Whether the command is clipped into the SP instead of constrained.
    pub fn clips(self) -> bool {
        self == Scheme::EClip
    }

    /// "C", "D", "E", "E clip", ...
    pub fn label(self) -> &'static str {
        match self {
            Scheme::Formulation(f) => f.label(),
            Scheme::EClip => "E clip",
        }
    }

    /// The constraint set of this scheme under `mode`.
    pub fn constraint_set(self, mode: ConstraintMode) -> ConstraintSet {
        match (self.clips(), mode) {
            (true, _) => ConstraintSet::RateOnly,
            (false, ConstraintMode::Hard) => ConstraintSet::ZmpAndRate,
            (false, ConstraintMode::Soft) => ConstraintSet::soft(),
        }
    }
}

impl fmt::Display for Scheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

impl FromStr for Scheme {
    type Err = ParseError;
    /// A formulation name, or `Eclip` / `E-clip` / `E clip`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key: String = s.chars().filter(|c| !matches!(c, ' ' | '-' | '_')).collect();
        if key.eq_ignore_ascii_case("eclip") {
            return Ok(Scheme::EClip);
        }
        s.parse().map(Scheme::Formulation)
    }
}

/// The CLI's choices: every formulation by its label (as [`Formulation`]'s
/// `FromStr` spells it, with its aliases) and `Eclip` (alias `E-clip`, `E clip`,
/// `E_clip`). A data-carrying enum, so written out rather than derived.
#[cfg(feature = "clap")]
impl clap::ValueEnum for Scheme {
    fn value_variants<'a>() -> &'a [Self] {
        &[
            Scheme::Formulation(Formulation::A),
            Scheme::Formulation(Formulation::B),
            Scheme::Formulation(Formulation::C),
            Scheme::Formulation(Formulation::DPrime),
            Scheme::Formulation(Formulation::D),
            Scheme::Formulation(Formulation::E),
            Scheme::EClip,
        ]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        use clap::builder::PossibleValue;
        Some(match self {
            Scheme::Formulation(Formulation::DPrime) => PossibleValue::new("D'").aliases(["DP", "D_PRIME", "DPRIME"]),
            Scheme::Formulation(f) => PossibleValue::new(f.label()),
            Scheme::EClip => PossibleValue::new("Eclip").aliases(["E-clip", "E clip", "E_clip"]),
        })
    }
}

impl serde::Serialize for Scheme {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

impl serde::Serialize for ConstraintMode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

/// How the ZMP constraints are posed in a closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ConstraintMode {
    /// The paper's protocol: hard ZMP constraints; an infeasible QP is a failure.
    #[default]
    Hard,
    /// Slack variables with an exact L1 penalty: the QP always has a solution and a
    /// run fails only physically. How a robot would run it.
    Soft,
}

impl ConstraintMode {
    pub fn label(self) -> &'static str {
        match self {
            ConstraintMode::Hard => "hard",
            ConstraintMode::Soft => "soft",
        }
    }
}

impl FromStr for ConstraintMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "hard" => Ok(ConstraintMode::Hard),
            "soft" => Ok(ConstraintMode::Soft),
            other => Err(format!("unknown constraint mode `{other}` (hard, soft)")),
        }
    }
}

/// How the MPC's QP is posed: condensed (U only, as the paper) or sparse
/// (stage-wise, banded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum QpForm {
    #[default]
    Condensed,
    Sparse,
}

impl QpForm {
    pub fn label(self) -> &'static str {
        match self {
            QpForm::Condensed => "condensed",
            QpForm::Sparse => "sparse",
        }
    }

    /// Our fast backend for this form.
    pub fn backend(self) -> BackendKind {
        match self {
            // Warm-started dual active set on U (Goldfarb–Idnani): the paper's QP.
            QpForm::Condensed => BackendKind::DualActiveSet,
            QpForm::Sparse => BackendKind::Riccati,
        }
    }
}

impl serde::Serialize for QpForm {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

impl FromStr for QpForm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "condensed" => Ok(QpForm::Condensed),
            "sparse" => Ok(QpForm::Sparse),
            other => Err(format!("unknown QP form `{other}` (condensed, sparse)")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemes_parse_and_pose_their_constraints() {
        assert_eq!("E clip".parse::<Scheme>().unwrap(), Scheme::EClip);
        assert_eq!("eclip".parse::<Scheme>().unwrap(), Scheme::EClip);
        assert_eq!("D".parse::<Scheme>().unwrap(), Scheme::Formulation(Formulation::D));
        assert!("F".parse::<Scheme>().is_err());
        assert_eq!(
            Scheme::EClip.constraint_set(ConstraintMode::Hard),
            ConstraintSet::RateOnly
        );
        assert_eq!(
            Scheme::Formulation(Formulation::C).constraint_set(ConstraintMode::Hard),
            ConstraintSet::ZmpAndRate
        );
        assert!(matches!(
            Scheme::Formulation(Formulation::D).constraint_set(ConstraintMode::Soft),
            ConstraintSet::SoftZmp { .. }
        ));
    }
}
