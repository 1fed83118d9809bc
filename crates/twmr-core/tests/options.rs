//! The option tables of `twmr_core::options`: each option's getter and
//! setter address one and the same field, names are unique and listed, the
//! enumerated names round-trip, and the setters refuse what the old binding
//! refused (the binding only converts).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use twmr_core::cascade::CascadeOptions;
use twmr_core::command::Interpolation;
use twmr_core::constraints::ConstraintMode;
use twmr_core::lqr::LqrOptions;
use twmr_core::mpc::{MpcOptions, MpcSolver};
use twmr_core::observers::ObserverGain;
use twmr_core::options::{
    ControllerKind, LoadMode, Named, OptionKind, OptionValue, Options, Preset,
};
use twmr_core::pfc::{CoincidenceRounding, EmSign, OffsetFree, PfcOptions};
use twmr_core::plant::Integrator;
use twmr_core::shared::{B3Source, LatchSource, LoadEstimation, PitchCommand};
use twmr_core::CoreError;

/// `f::<O>()` for the options struct `O` of every controller.
macro_rules! every_table {
    ($f:ident) => {
        $f::<PfcOptions>();
        $f::<CascadeOptions>();
        $f::<LqrOptions>();
        $f::<MpcOptions>();
    };
}

/// A value of the option's kind other than `v` (or any value for `Unset`).
fn other(kind: OptionKind, v: OptionValue<'static>) -> OptionValue<'static> {
    match (kind, v) {
        (OptionKind::Number, OptionValue::Number(x)) if x.is_finite() => {
            OptionValue::Number(x * 1.5 + 0.25)
        }
        (OptionKind::Number, _) => OptionValue::Number(0.75),
        (OptionKind::Flag, OptionValue::Flag(b)) => OptionValue::Flag(!b),
        (OptionKind::Flag, _) => OptionValue::Flag(true),
        (OptionKind::Count { .. }, OptionValue::Count(n)) => OptionValue::Count(n + 1),
        (OptionKind::Count { .. }, _) => OptionValue::Count(7),
        (OptionKind::Pair, OptionValue::Pair([a, b])) => OptionValue::Pair([a + 1.0, b + 2.0]),
        (OptionKind::Pair, _) => OptionValue::Pair([1.0, 2.0]),
        (OptionKind::Name { names }, v) => {
            let current = match v {
                OptionValue::Name(s) => s,
                _ => "",
            };
            let pick = names.split(", ").find(|n| *n != current).unwrap();
            OptionValue::Name(pick)
        }
    }
}

/// For every option: setting a different value makes its getter return that
/// value and changes no other option's value, except where one option is
/// documented to set others (`preset`, `load_estimation`). Starting from a
/// base where the dependent options apply (`load_estimation = "continuous"`)
/// covers `load_update_period` and `update_inertias` too.
fn each_option_is_one_field<O: Options + PartialEq + core::fmt::Debug>(base: O) {
    for info in O::OPTIONS {
        if matches!(info.name, "preset" | "load_estimation") {
            continue;
        }
        let mut o = base;
        let before: Vec<_> = O::OPTIONS.iter().map(|i| i.get(&o)).collect();
        let v = other(info.kind, info.get(&o));
        info.set(&mut o, v)
            .unwrap_or_else(|e| panic!("{}: {e}", info.name));
        assert_eq!(info.get(&o), v, "{} reads what it wrote", info.name);
        assert_ne!(o, base, "{} changes the struct", info.name);
        for (j, i) in O::OPTIONS.iter().enumerate() {
            if i.name != info.name && !matches!(i.name, "preset") {
                assert_eq!(i.get(&o), before[j], "{} left {} alone", info.name, i.name);
            }
        }
        // Writing the old value back restores the struct exactly.
        if before[O::OPTIONS.iter().position(|i| i.name == info.name).unwrap()]
            != OptionValue::Unset
        {
            info.set(&mut o, info.get(&base)).unwrap();
            assert_eq!(o, base, "{} round trip", info.name);
        }
    }
}

fn continuous<O: Options>() -> O {
    let mut o = O::default();
    o.set("load_estimation", OptionValue::Name("continuous"))
        .unwrap();
    o
}

#[test]
fn every_option_reads_and_writes_one_field() {
    fn check<O: Options + PartialEq + core::fmt::Debug>() {
        each_option_is_one_field(continuous::<O>());
    }
    every_table!(check);
}

fn names_are_listed<O: Options>() {
    let names: Vec<&str> = O::OPTIONS.iter().map(|i| i.name).collect();
    assert_eq!(names.join(", "), O::NAMES);
    let mut sorted = names.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len(), "option names are unique");
    for i in O::OPTIONS {
        assert!(
            !i.doc().is_empty() && !i.doc().starts_with(" "),
            "{} has a doc",
            i.name
        );
    }
    match O::option("no_such_option") {
        Err(CoreError::UnknownName { what, expected, .. }) => {
            assert_eq!(what, O::WHAT);
            assert_eq!(expected, O::NAMES);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn option_names_are_unique_and_listed() {
    every_table!(names_are_listed);
}

/// The defaults are the structs' `Default`: setting every option to its
/// default (in table order) gives the default struct back.
#[test]
fn defaults_come_from_the_structs() {
    fn check<O: Options + PartialEq + core::fmt::Debug>() {
        let mut o = O::default();
        for i in O::OPTIONS {
            let d = i.default_value();
            if d != OptionValue::Unset {
                i.set(&mut o, d).unwrap();
            }
        }
        assert_eq!(o, O::default());
    }
    every_table!(check);
    let p = PfcOptions::option("ts").unwrap();
    assert_eq!(p.default_value(), OptionValue::Number(1e-3));
    assert_eq!(
        PfcOptions::option("preset").unwrap().default_value(),
        OptionValue::Name("default")
    );
}

fn round_trips<T: Named + core::fmt::Debug>() {
    let names: Vec<&str> = T::ALL.iter().map(|v| v.name()).collect();
    assert_eq!(names.join(", "), T::NAMES, "{}", T::WHAT);
    for &v in T::ALL {
        assert_eq!(T::parse(v.name()).unwrap(), v);
    }
    assert_eq!(
        T::parse("bogus"),
        Err(CoreError::UnknownName {
            what: T::WHAT,
            name: "bogus".into(),
            expected: T::NAMES
        })
    );
}

#[test]
fn every_enum_parses_its_names() {
    macro_rules! each {
        ($($t:ty),+) => { $(round_trips::<$t>();)+ };
    }
    each!(
        Integrator,
        Interpolation,
        ConstraintMode,
        MpcSolver,
        CoincidenceRounding,
        B3Source,
        EmSign,
        PitchCommand,
        ObserverGain,
        LatchSource,
        LoadMode,
        Preset,
        ControllerKind,
        OffsetFree
    );
    // The inherent `from_name` agrees with the trait.
    for &v in OffsetFree::ALL {
        assert_eq!(OffsetFree::from_name(v.name()), Some(v));
    }
    assert_eq!(B3Source::from_name("paper_45"), Some(B3Source::Paper45));
    assert_eq!(EmSign::from_name("x"), None);
}

/// `load_update_period` and `update_inertias` are fields of the continuous
/// mode only: refused otherwise (as the binding refused them), accepted after
/// `load_estimation = "continuous"` or the paper preset (which is
/// continuous); switching to continuous from another mode starts at 10
/// ticks without inertia updates, and re-selecting it keeps the period.
#[test]
fn dependent_options_need_continuous_estimation() {
    let mut o = PfcOptions::default();
    assert_eq!(
        o.set("load_update_period", OptionValue::Count(5)),
        Err(CoreError::OptionNeeds {
            name: "load_update_period",
            needs: "load_estimation=\"continuous\""
        })
    );
    assert!(o.set("update_inertias", OptionValue::Flag(true)).is_err());
    assert_eq!(o.get("load_update_period").unwrap(), OptionValue::Unset);
    o.set("preset", OptionValue::Name("paper")).unwrap();
    o.set("load_update_period", OptionValue::Count(5)).unwrap();
    o.set("load_estimation", OptionValue::Name("continuous"))
        .unwrap();
    assert_eq!(
        o.shared.load_estimation,
        LoadEstimation::Continuous {
            period: 5,
            update_inertias: false
        }
    );
    let mut c = CascadeOptions::default();
    c.set("load_estimation", OptionValue::Name("continuous"))
        .unwrap();
    assert_eq!(c.shared.load_estimation, LoadMode::CONTINUOUS);
}

/// Whole numbers are checked against the field's type (the old binding
/// saturated at `u32::MAX`), and values of the wrong kind are refused.
#[test]
fn values_are_checked_against_the_field() {
    let mut o = MpcOptions::default();
    let big = u64::from(u32::MAX) + 1;
    assert!(matches!(
        o.set("max_iter", OptionValue::Count(big)),
        Err(CoreError::InvalidArgument {
            name: "max_iter",
            ..
        })
    ));
    o.set("max_iter", OptionValue::Count(u64::from(u32::MAX)))
        .unwrap();
    assert_eq!(o.max_iter, u32::MAX);
    assert!(matches!(
        o.set("horizon", OptionValue::Number(3.0)),
        Err(CoreError::InvalidArgument {
            name: "horizon",
            ..
        })
    ));
    assert!(matches!(
        o.set("solver", OptionValue::Name("simplex")),
        Err(CoreError::UnknownName { what: "solver", .. })
    ));
    let mut p = PfcOptions::default();
    p.set("preset", OptionValue::Name("paper")).unwrap();
    assert_eq!(p, PfcOptions::paper());
    assert_eq!(p.get("preset").unwrap(), OptionValue::Name("paper"));
    p.set("n_h", OptionValue::Count(2)).unwrap();
    assert_eq!(p.get("preset").unwrap(), OptionValue::Unset);
}
