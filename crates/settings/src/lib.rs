//! The one settings pattern of poise, after Clarabel.rs's `settings.rs`.
//!
//! Every settings struct of the workspace is declared through [`settings!`]: a plain
//! struct with public fields, a `Default` that holds the specification's values, one
//! by-value setter per field (`Params::default().n(500).dt(0.005)`), and
//! `validate_as_update(prev)`, which refuses a change to a field marked `[setup]` (a
//! field that sized buffers or shaped matrices at construction) before running the
//! struct's own `validate()`. Each struct writes its `validate()` by hand, because
//! what is valid is the struct's own business; the macro makes it impossible to
//! forget: `validate_as_update` calls it.
//!
//! A struct whose defaults depend on what it configures (a robot's URDF, a gait) is
//! declared with the `no_default` form of [`settings!`] and keeps a hand-written
//! constructor.
//!
//! ```
//! #[derive(Debug, PartialEq)]
//! pub enum MyError {
//!     Fixed(poise_settings::SetupFieldChanged),
//!     NotPositive(&'static str),
//! }
//! impl From<poise_settings::SetupFieldChanged> for MyError {
//!     fn from(e: poise_settings::SetupFieldChanged) -> Self {
//!         MyError::Fixed(e)
//!     }
//! }
//!
//! poise_settings::settings! {
//!     /// Horizon and weights.
//!     #[derive(Debug, Clone, Copy, PartialEq)]
//!     pub struct Horizon => MyError {
//!         /// Steps (sizes the buffers).
//!         [setup] pub n: usize = 250,
//!         /// Input weight.
//!         pub r: f64 = 1e-6,
//!     }
//! }
//!
//! impl Horizon {
//!     pub fn validate(&self) -> Result<(), MyError> {
//!         if self.r > 0.0 { Ok(()) } else { Err(MyError::NotPositive("r")) }
//!     }
//! }
//!
//! let setup = Horizon::default();
//! assert_eq!((setup.n, setup.r), (250, 1e-6));
//! assert!(setup.r(1e-4).validate_as_update(&setup).is_ok());
//! assert_eq!(
//!     setup.n(500).validate_as_update(&setup),
//!     Err(MyError::Fixed(poise_settings::SetupFieldChanged { field: "n" }))
//! );
//! assert_eq!(setup.r(-1.0).validate_as_update(&setup), Err(MyError::NotPositive("r")));
//! assert_eq!(Horizon::SETUP_FIELDS, &["n"]);
//! ```

/// An update tried to change a field that is fixed once the object it configures is
/// built (a horizon length, a sampling period, a buffer size).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("`{field}` is fixed at setup and cannot change in an update (build a new object instead)")]
pub struct SetupFieldChanged {
    /// The field's name.
    pub field: &'static str,
}

/// Declares a settings struct: fields with their defaults, `[setup]` before a field
/// that cannot change after construction, and after `=>` the error type of the
/// struct's hand-written `validate(&self) -> Result<(), Error>`, which must implement
/// `From<SetupFieldChanged>`. See the crate documentation for an example.
///
/// A struct whose defaults depend on what it configures (a robot's URDF, a gait) has
/// no meaningful `Default`: write `=> Error, no_default` and leave out the `= default`
/// of every field; the struct's hand-written constructor then holds the defaults, and
/// the setters, `SETUP_FIELDS` and `validate_as_update` are generated as usual.
///
/// ```
/// #[derive(Debug, PartialEq)]
/// pub struct Fixed(poise_settings::SetupFieldChanged);
/// impl From<poise_settings::SetupFieldChanged> for Fixed {
///     fn from(e: poise_settings::SetupFieldChanged) -> Self {
///         Fixed(e)
///     }
/// }
///
/// poise_settings::settings! {
///     /// A robot's log settings: no default robot.
///     #[derive(Debug, Clone, PartialEq)]
///     pub struct RobotLog => Fixed, no_default {
///         /// The robot (sizes the layout).
///         [setup] pub urdf: String,
///         /// Arrow length per newton.
///         pub scale: f64,
///     }
/// }
///
/// impl RobotLog {
///     pub fn new(urdf: &str) -> Self {
///         Self { urdf: urdf.to_owned(), scale: 2e-3 }
///     }
///     pub fn validate(&self) -> Result<(), Fixed> {
///         Ok(())
///     }
/// }
///
/// let setup = RobotLog::new("<robot/>");
/// assert!(setup.clone().scale(1e-3).validate_as_update(&setup).is_ok());
/// assert_eq!(
///     setup.clone().urdf(String::new()).validate_as_update(&setup),
///     Err(Fixed(poise_settings::SetupFieldChanged { field: "urdf" }))
/// );
/// ```
#[macro_export]
macro_rules! settings {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident => $error:ty, no_default {
            $(
                $(#[$field_meta:meta])*
                $([$setup:ident])?
                pub $field:ident : $ty:ty
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $(
                $(#[$field_meta])*
                pub $field: $ty,
            )*
        }

        $crate::__settings_impl! {
            $name => $error { $($([$setup])? $field : $ty,)* }
        }
    };
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident => $error:ty {
            $(
                $(#[$field_meta:meta])*
                $([$setup:ident])?
                pub $field:ident : $ty:ty = $default:expr
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $(
                $(#[$field_meta])*
                pub $field: $ty,
            )*
        }

        impl ::core::default::Default for $name {
            fn default() -> Self {
                Self { $($field: $default,)* }
            }
        }

        $crate::__settings_impl! {
            $name => $error { $($([$setup])? $field : $ty,)* }
        }
    };
}

/// The setters, `SETUP_FIELDS`, `changed_setup_field` and `validate_as_update` of a
/// struct declared with [`settings!`].
#[doc(hidden)]
#[macro_export]
macro_rules! __settings_impl {
    (
        $name:ident => $error:ty { $($([$setup:ident])? $field:ident : $ty:ty,)* }
    ) => {
        impl $name {
            /// The fields fixed at construction: `validate_as_update` refuses a change
            /// to any of them.
            pub const SETUP_FIELDS: &'static [&'static str] =
                &[$($($crate::__setup_marker!($setup, $field),)?)*];

            $(
                #[doc = concat!("Sets `", stringify!($field), "` (by value, for chaining).")]
                #[must_use]
                pub fn $field(mut self, value: $ty) -> Self {
                    self.$field = value;
                    self
                }
            )*

            /// The first setup-only field in which `self` differs from `prev`.
            pub fn changed_setup_field(&self, prev: &Self) -> ::core::option::Option<&'static str> {
                $($(
                    let _ = $crate::__setup_marker!($setup, $field);
                    if self.$field != prev.$field {
                        return ::core::option::Option::Some(stringify!($field));
                    }
                )?)*
                let _ = prev;
                ::core::option::Option::None
            }

            /// Checks `self` as a replacement for `prev` in an object already built:
            /// no setup-only field may change, and `self` must pass `validate()`.
            pub fn validate_as_update(&self, prev: &Self) -> ::core::result::Result<(), $error> {
                if let ::core::option::Option::Some(field) = self.changed_setup_field(prev) {
                    return ::core::result::Result::Err($crate::SetupFieldChanged { field }.into());
                }
                self.validate()
            }
        }
    };
}

/// Accepts only the marker `setup` and yields the field's name (a typo such as
/// `[stup]` is a compile error, not a silently mutable field).
#[doc(hidden)]
#[macro_export]
macro_rules! __setup_marker {
    (setup, $field:ident) => {
        stringify!($field)
    };
}

#[cfg(test)]
mod tests {
    #[derive(Debug, PartialEq)]
    enum TestError {
        Fixed(crate::SetupFieldChanged),
        Bad,
    }
    impl From<crate::SetupFieldChanged> for TestError {
        fn from(e: crate::SetupFieldChanged) -> Self {
            TestError::Fixed(e)
        }
    }

    /// The one rule of the test structs: a finite gain.
    fn finite_gain(gain: f64) -> Result<(), TestError> {
        if gain.is_finite() {
            Ok(())
        } else {
            Err(TestError::Bad)
        }
    }

    settings! {
        #[derive(Debug, Clone, PartialEq)]
        struct Two => TestError {
            [setup] pub size: usize = 3,
            [setup] pub name: String = "a".to_string(),
            pub gain: f64 = 0.5,
        }
    }

    impl Two {
        fn validate(&self) -> Result<(), TestError> {
            finite_gain(self.gain)
        }
    }

    #[test]
    fn setup_fields_are_refused_in_declaration_order_and_others_validated() {
        let a = Two::default();
        assert_eq!(Two::SETUP_FIELDS, &["size", "name"]);
        assert_eq!(a.clone().gain(2.0).validate_as_update(&a), Ok(()));
        let both = a.clone().size(4).name("b".into());
        assert_eq!(both.changed_setup_field(&a), Some("size"));
        assert_eq!(
            a.clone().name("b".into()).validate_as_update(&a),
            Err(TestError::Fixed(crate::SetupFieldChanged { field: "name" }))
        );
        assert_eq!(a.clone().gain(f64::NAN).validate_as_update(&a), Err(TestError::Bad));
    }

    settings! {
        #[derive(Debug, Clone, PartialEq)]
        struct NoDefault => TestError, no_default {
            [setup] pub size: usize,
            pub gain: f64,
        }
    }

    impl NoDefault {
        fn validate(&self) -> Result<(), TestError> {
            finite_gain(self.gain)
        }
    }

    #[test]
    fn no_default_form_generates_setters_and_the_update_check() {
        let a = NoDefault { size: 2, gain: 1.0 };
        assert_eq!(NoDefault::SETUP_FIELDS, &["size"]);
        assert_eq!(a.clone().gain(3.0), NoDefault { size: 2, gain: 3.0 });
        assert_eq!(a.clone().gain(3.0).validate_as_update(&a), Ok(()));
        assert_eq!(
            a.clone().size(5).validate_as_update(&a),
            Err(TestError::Fixed(crate::SetupFieldChanged { field: "size" }))
        );
        assert_eq!(a.clone().gain(f64::NAN).validate_as_update(&a), Err(TestError::Bad));
    }
}
