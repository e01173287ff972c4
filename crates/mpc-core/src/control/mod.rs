//! Control: the fixed-rate MPC of one axis ([`Mpc`]) and the two axes of a biped on two
//! threads ([`TwoAxisMpc`]).

pub(crate) mod mpc;
pub(crate) mod stepping;
pub(crate) mod two_axis;

pub use mpc::{
    Command, CommandSource, Measurement, Mpc, MpcConfig, MpcSetupError, Preview, StepError, TickProgress, FAST_PATH_TOL,
};
pub use stepping::{SteppingCommand, SteppingConfig, SteppingMpc};
pub use two_axis::{AxisError, TwoAxisCommands, TwoAxisMpc, TwoAxisSettings, TwoAxisSetupError};
