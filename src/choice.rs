//! The value parser of the closed choices: a library enum's `clap::ValueEnum`
//! lists the choices in `--help`, its `FromStr` parses them. Parsing through
//! `FromStr` keeps every spelling the library accepts (aliases, any case, `D'`)
//! and its error message (`unknown formulation ...`) word for word.

use std::ffi::OsStr;
use std::marker::PhantomData;
use std::str::FromStr;

use clap::builder::{PossibleValue, TypedValueParser};
use clap::ValueEnum;

/// The value parser of a closed choice `T`: `#[arg(value_parser = closed::<T>())]`.
pub fn closed<T>() -> Closed<T> {
    Closed(PhantomData)
}

/// See [`closed`].
pub struct Closed<T>(PhantomData<fn() -> T>);

impl<T> Clone for Closed<T> {
    fn clone(&self) -> Self {
        Closed(PhantomData)
    }
}

impl<T> TypedValueParser for Closed<T>
where
    T: ValueEnum + FromStr + Clone + Send + Sync + 'static,
    T::Err: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    type Value = T;

    fn parse_ref(&self, cmd: &clap::Command, arg: Option<&clap::Arg>, value: &OsStr) -> Result<T, clap::Error> {
        (|s: &str| s.parse::<T>()).parse_ref(cmd, arg, value)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(
            T::value_variants().iter().filter_map(ValueEnum::to_possible_value),
        ))
    }
}
