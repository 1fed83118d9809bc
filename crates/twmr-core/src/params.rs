//! Physical parameters of the robot, validated at construction.
//!
//! Names are the Python/TOML names; each field's doc gives the paper's symbol
//! (Table I) and its unit. Defaults are the reference robot of docs/model.md
//! (section 4): the paper publishes no numbers.

use crate::error::CoreError;

/// Which range a parameter must lie in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// Finite and strictly positive.
    Positive,
    /// Finite and zero or positive.
    NonNegative,
    /// Finite and at least `1e-9` (a smoothing scale that divides: below
    /// that, `x / scale` overflows and the dynamics turn `NaN`).
    AtLeastNano,
}

impl Constraint {
    fn expected(self) -> &'static str {
        match self {
            Constraint::Positive => "a finite number > 0",
            Constraint::NonNegative => "a finite number >= 0",
            Constraint::AtLeastNano => "a finite number >= 1e-9",
        }
    }
    fn holds(self, x: f64) -> bool {
        x.is_finite()
            && match self {
                Constraint::Positive => x > 0.0,
                Constraint::NonNegative => x >= 0.0,
                Constraint::AtLeastNano => x >= 1e-9,
            }
    }
}

/// The value of one parameter: a scalar or a principal-inertia triple.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FieldValue {
    /// A scalar.
    Scalar(f64),
    /// Three principal values (roll x, pitch y, yaw z axes of the body).
    Vector3([f64; 3]),
}

/// Static description of one parameter.
#[derive(Clone, Copy, Debug)]
pub struct FieldInfo {
    /// Python/TOML name.
    pub name: &'static str,
    /// The paper's symbol (or a descriptive symbol where the paper has none).
    pub symbol: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Allowed range of every component.
    pub constraint: Constraint,
    /// `true` for an inertia triple.
    pub is_vector: bool,
}

trait ParamValue: Copy {
    const IS_VECTOR: bool;
    fn to_value(self) -> FieldValue;
    fn from_value(v: FieldValue) -> Option<Self>;

    /// Every component within `c`.
    fn check(self, field: &'static str, c: Constraint) -> Result<(), CoreError> {
        let one = |value: f64| {
            if c.holds(value) {
                Ok(())
            } else {
                Err(CoreError::InvalidParameter {
                    field,
                    value,
                    expected: c.expected(),
                })
            }
        };
        match self.to_value() {
            FieldValue::Scalar(x) => one(x),
            FieldValue::Vector3(v) => v.into_iter().try_for_each(one),
        }
    }
}

/// [`ParamValue`] for a field type held as `FieldValue::$variant`.
macro_rules! param_value {
    ($ty:ty, $variant:ident, $is_vector:literal) => {
        impl ParamValue for $ty {
            const IS_VECTOR: bool = $is_vector;
            fn to_value(self) -> FieldValue {
                FieldValue::$variant(self)
            }
            fn from_value(v: FieldValue) -> Option<Self> {
                match v {
                    FieldValue::$variant(x) => Some(x),
                    _ => None,
                }
            }
        }
    };
}

param_value!(f64, Scalar, false);
param_value!([f64; 3], Vector3, true);

macro_rules! robot_params {
    ($(
        $(#[doc = $doc:literal])*
        $name:ident : $ty:ty = $default:expr, $sym:literal, $unit:literal, $c:ident;
    )*) => {
        /// Physical parameters of the two-wheeled robot with an arm.
        ///
        /// Construct with [`RobotParams::default`] (the reference robot) and
        /// change fields, then call [`RobotParams::validate`]; or use
        /// [`RobotParams::set`] by name. [`crate::plant::Plant::new`]
        /// validates again, so an invalid set can never reach the dynamics.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct RobotParams {
            $( $(#[doc = $doc])* pub $name: $ty, )*
        }

        impl Default for RobotParams {
            fn default() -> Self {
                Self { $( $name: $default, )* }
            }
        }

        /// Every parameter, in declaration order.
        pub const FIELDS: &[FieldInfo] = &[
            $( FieldInfo {
                name: stringify!($name),
                symbol: $sym,
                unit: $unit,
                constraint: Constraint::$c,
                is_vector: <$ty as ParamValue>::IS_VECTOR,
            }, )*
        ];

        impl RobotParams {
            /// Check every field against its range.
            ///
            /// # Errors
            /// [`CoreError::InvalidParameter`] naming the first bad field.
            pub fn validate(&self) -> Result<(), CoreError> {
                $( ParamValue::check(self.$name, stringify!($name), Constraint::$c)?; )*
                Ok(())
            }

            /// The value of the field called `name`, or `None` if there is none.
            pub fn get(&self, name: &str) -> Option<FieldValue> {
                match name {
                    $( stringify!($name) => Some(ParamValue::to_value(self.$name)), )*
                    _ => None,
                }
            }

            /// Set the field called `name` after checking its range.
            ///
            /// Returns `Ok(false)` if there is no such field (the caller
            /// reports unknown names in its own terms).
            ///
            /// # Errors
            /// [`CoreError::InvalidParameter`] if the value is out of range or
            /// is a scalar where a triple is expected (or the reverse).
            pub fn set(&mut self, name: &str, value: FieldValue) -> Result<bool, CoreError> {
                match name {
                    $( stringify!($name) => {
                        let v = <$ty as ParamValue>::from_value(value).ok_or(
                            CoreError::InvalidParameter {
                                field: stringify!($name),
                                value: f64::NAN,
                                expected: if <$ty as ParamValue>::IS_VECTOR {
                                    "three numbers"
                                } else {
                                    "a single number"
                                },
                            },
                        )?;
                        ParamValue::check(v, stringify!($name), Constraint::$c)?;
                        self.$name = v;
                        Ok(true)
                    } )*
                    _ => Ok(false),
                }
            }
        }
    };
}

robot_params! {
    /// g: gravitational acceleration (m/s^2).
    gravity: f64 = 9.81, "g", "m/s^2", Positive;
    /// R_w: wheel radius (m).
    wheel_radius: f64 = 0.10, "R_w", "m", Positive;
    /// L_t: tread, the distance between the wheel contact points (m).
    tread: f64 = 0.40, "L_t", "m", Positive;
    /// m_w: mass of each wheel (kg).
    wheel_mass: f64 = 1.0, "m_w", "kg", Positive;
    /// I_ws: spin inertia of each wheel about its axle (kg m^2).
    wheel_spin_inertia: f64 = 0.005, "I_ws", "kg m^2", Positive;
    /// I_wd: diametral inertia of each wheel about its centre (kg m^2).
    wheel_diametral_inertia: f64 = 0.0025, "I_wd", "kg m^2", Positive;
    /// m_b: body mass (kg).
    body_mass: f64 = 10.0, "m_b", "kg", Positive;
    /// l_p: distance from the wheel axle to the body's centre of gravity (m).
    body_com_height: f64 = 0.25, "l_p", "m", NonNegative;
    /// (I_bx, I_by, I_bz): body principal inertias at its centre of gravity
    /// about the body's roll, pitch and yaw axes (kg m^2).
    body_inertia: [f64; 3] = [0.30, 0.30, 0.05], "I_b", "kg m^2", Positive;
    /// L_p: distance from the wheel axle to the arm joint (m).
    arm_joint_height: f64 = 0.50, "L_p", "m", Positive;
    /// m_a: arm mass (kg).
    arm_mass: f64 = 2.0, "m_a", "kg", Positive;
    /// l_a: distance from the arm joint to the arm's centre of gravity (m).
    arm_com_length: f64 = 0.20, "l_a", "m", NonNegative;
    /// (I_ax, I_ay, I_az): arm principal inertias at its centre of gravity
    /// (kg m^2); I_ay is about the joint axis.
    arm_inertia: [f64; 3] = [0.03, 0.03, 0.002], "I_a", "kg m^2", Positive;
    /// m_l: load mass, a point mass on the arm (kg). The default is the
    /// paper scenario's 3 kg load.
    load_mass: f64 = 3.0, "m_l", "kg", NonNegative;
    /// l_l: distance from the arm joint to the load (m).
    load_distance: f64 = 0.40, "l_l", "m", NonNegative;
    /// n_w: wheel motor gear ratio (-).
    wheel_gear_ratio: f64 = 20.0, "n_w", "-", Positive;
    /// n_a: arm motor gear ratio (-).
    arm_gear_ratio: f64 = 20.0, "n_a", "-", Positive;
    /// J_mw: rotor inertia of each wheel motor, on the motor side; it appears
    /// as n_w^2 J_mw at the wheel (kg m^2).
    wheel_rotor_inertia: f64 = 0.0, "J_mw", "kg m^2", NonNegative;
    /// J_ma: rotor inertia of the arm motor, on the motor side; it appears as
    /// n_a^2 J_ma at the joint (kg m^2).
    arm_rotor_inertia: f64 = 0.0, "J_ma", "kg m^2", NonNegative;
    /// tau_limit: wheel motor torque limit, motor side (N m, Table II).
    wheel_torque_limit: f64 = 1.25, "tau_limit", "N m", Positive;
    /// tau_a^limit: arm motor torque limit, motor side (N m).
    arm_torque_limit: f64 = 2.0, "tau_a_limit", "N m", Positive;
    /// b_w: viscous friction at each wheel axle, on the wheel-body relative
    /// rate (N m s/rad).
    wheel_viscous_friction: f64 = 0.0, "b_w", "N m s/rad", NonNegative;
    /// c_w: Coulomb friction at each wheel axle (N m).
    wheel_coulomb_friction: f64 = 0.0, "c_w", "N m", NonNegative;
    /// b_a: viscous friction at the arm joint (N m s/rad).
    arm_viscous_friction: f64 = 0.0, "b_a", "N m s/rad", NonNegative;
    /// c_a: Coulomb friction at the arm joint (N m).
    arm_coulomb_friction: f64 = 0.0, "c_a", "N m", NonNegative;
    /// omega_c: Coulomb friction is `c tanh(omega / omega_c)`, a smooth sign
    /// so that fixed-step integrators stay accurate (rad/s). Not in the paper.
    friction_smoothing_velocity: f64 = 0.01, "omega_c", "rad/s", AtLeastNano;
}

impl RobotParams {
    /// Check that the parameters describe rigid bodies that can exist, beyond
    /// the range of each field that [`RobotParams::validate`] checks:
    ///
    /// - the principal inertias of the body and of the arm each satisfy the
    ///   triangle inequality `I_i <= I_j + I_k` (true of every rigid body,
    ///   since `I_x = sum m (y^2 + z^2)` and so on);
    /// - the wheel, with principal inertias `(I_wd, I_ws, I_wd)`, satisfies it
    ///   too: `I_ws <= 2 I_wd`;
    /// - the wheel's spin inertia is at most that of its whole mass at the
    ///   rim: `I_ws <= m_w R_w^2`.
    ///
    /// Each holds with a relative slack of `1e-9`. The dynamics run with any
    /// validated set; this check is what `twmr.RobotParams` applies unless
    /// built with `allow_implausible=True`.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first field that breaks one.
    pub fn check_physical(&self) -> Result<(), CoreError> {
        let slack = 1.0 + 1e-9;
        let triangle =
            |i: [f64; 3]| (0..3).find(|&k| i[k] > slack * (i[(k + 1) % 3] + i[(k + 2) % 3]));
        for (field, inertia) in [
            ("body_inertia", self.body_inertia),
            ("arm_inertia", self.arm_inertia),
        ] {
            if let Some(k) = triangle(inertia) {
                return Err(CoreError::InvalidParameter {
                    field,
                    value: inertia[k],
                    expected: "principal inertias with each <= the sum of the other two \
                               (the triangle inequality of a rigid body)",
                });
            }
        }
        if self.wheel_spin_inertia > slack * 2.0 * self.wheel_diametral_inertia {
            return Err(CoreError::InvalidParameter {
                field: "wheel_spin_inertia",
                value: self.wheel_spin_inertia,
                expected:
                    "at most 2 * wheel_diametral_inertia (the triangle inequality of a rigid body)",
            });
        }
        let rim = self.wheel_mass * self.wheel_radius * self.wheel_radius;
        if self.wheel_spin_inertia > slack * rim {
            return Err(CoreError::InvalidParameter {
                field: "wheel_spin_inertia",
                value: self.wheel_spin_inertia,
                expected:
                    "at most wheel_mass * wheel_radius^2 (all of the wheel's mass at its rim)",
            });
        }
        Ok(())
    }

    /// The field description called `name`.
    pub fn field_info(name: &str) -> Option<&'static FieldInfo> {
        FIELDS.iter().find(|f| f.name == name)
    }
}

#[cfg(feature = "std")]
mod toml_io {
    use super::{FieldValue, RobotParams, FIELDS};
    use crate::error::CoreError;
    use std::format;
    use std::string::String;

    fn number(key: &str, v: &toml::Value) -> Result<f64, CoreError> {
        match v {
            toml::Value::Float(x) => Ok(*x),
            toml::Value::Integer(i) => Ok(*i as f64),
            other => Err(CoreError::Config {
                message: format!("`{key}`: expected a number, got {}", other.type_str()),
            }),
        }
    }

    impl RobotParams {
        /// Write every parameter as TOML, one `name = value` line each with
        /// the symbol and unit as a comment. Round-trips exactly through
        /// [`RobotParams::from_toml_str`].
        pub fn to_toml_string(&self) -> String {
            let mut out = String::from("# twmr robot parameters (SI units)\n");
            for f in FIELDS {
                let value = match self.get(f.name) {
                    Some(FieldValue::Scalar(x)) => format!("{x:?}"),
                    Some(FieldValue::Vector3([a, b, c])) => format!("[{a:?}, {b:?}, {c:?}]"),
                    None => continue,
                };
                out.push_str(&format!(
                    "{} = {}  # {}, {}\n",
                    f.name, value, f.symbol, f.unit
                ));
            }
            out
        }

        /// Read parameters from TOML text. Keys may sit at the top level or
        /// under a `[robot]` table; missing keys keep the reference robot's
        /// value, unknown keys are errors.
        ///
        /// # Errors
        /// [`CoreError::Config`] for TOML syntax errors, unknown keys and
        /// wrong types; [`CoreError::InvalidParameter`] for values out of
        /// range.
        pub fn from_toml_str(text: &str) -> Result<Self, CoreError> {
            let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
                // One line: where, and what (not the parser's quote of the
                // text, which spans lines).
                let at = e.span().map_or(0, |s| s.start.min(text.len()));
                let before = text.get(..at).unwrap_or("");
                let line = before.matches('\n').count() + 1;
                let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                CoreError::Config {
                    message: format!(
                        "TOML parse error at line {line}, column {column}: {}",
                        e.message().trim_end().replace('\n', "; ")
                    ),
                }
            })?;
            let table = match table.get("robot") {
                Some(toml::Value::Table(t)) => t.clone(),
                _ => table,
            };
            let mut p = RobotParams::default();
            for (key, v) in &table {
                let info = RobotParams::field_info(key).ok_or_else(|| CoreError::Config {
                    message: format!(
                        "unknown parameter `{key}` (known: {})",
                        FIELDS
                            .iter()
                            .map(|f| f.name)
                            .collect::<std::vec::Vec<_>>()
                            .join(", ")
                    ),
                })?;
                let value = if info.is_vector {
                    match v {
                        toml::Value::Array(a) if a.len() == 3 => FieldValue::Vector3([
                            number(key, &a[0])?,
                            number(key, &a[1])?,
                            number(key, &a[2])?,
                        ]),
                        _ => {
                            return Err(CoreError::Config {
                                message: format!("`{key}`: expected an array of three numbers"),
                            })
                        }
                    }
                } else {
                    FieldValue::Scalar(number(key, v)?)
                };
                p.set(key, value)?;
            }
            Ok(p)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_named() {
        RobotParams::default().validate().unwrap();
        assert_eq!(FIELDS.len(), 26);
        assert!(RobotParams::field_info("body_inertia").unwrap().is_vector);
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut p = RobotParams::default();
        let e = p.set("wheel_radius", FieldValue::Scalar(-1.0)).unwrap_err();
        assert!(matches!(
            e,
            CoreError::InvalidParameter {
                field: "wheel_radius",
                ..
            }
        ));
        p.body_inertia[1] = f64::NAN;
        let e = p.validate().unwrap_err();
        assert!(matches!(
            e,
            CoreError::InvalidParameter {
                field: "body_inertia",
                ..
            }
        ));
        assert_eq!(p.set("nope", FieldValue::Scalar(1.0)), Ok(false));
    }

    #[cfg(feature = "std")]
    #[test]
    fn toml_round_trip_is_exact() {
        let p = RobotParams {
            load_mass: 1.0 / 3.0,
            body_inertia: [0.1, 0.2 + 1e-17, 3e-5],
            ..Default::default()
        };
        let q = RobotParams::from_toml_str(&p.to_toml_string()).unwrap();
        assert_eq!(p, q);
        let e = RobotParams::from_toml_str("wheel_radus = 0.1").unwrap_err();
        assert!(e.to_string().contains("wheel_radus"));
        // A syntax error is one line, with where it is but not the text
        // (the parser's own message quotes the line under a caret).
        let e = RobotParams::from_toml_str("body_mass = 7\nroot:x:0:0:root").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("line 2, column 16") && !m.contains('\n'), "{m}");
        assert!(!m.contains("root:x"), "{m}");
        let q = RobotParams::from_toml_str("[robot]\nwheel_gear_ratio = 30").unwrap();
        assert_eq!(q.wheel_gear_ratio, 30.0);
    }
}
