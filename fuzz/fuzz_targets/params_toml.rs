//! `RobotParams::from_toml_str` (params.rs), the one text parser of
//! twmr-core, over arbitrary text.
//!
//! Asserted: no panic; an accepted text gives parameters that pass
//! `RobotParams::validate` (the parser checks every range) and that
//! round-trip exactly through `to_toml_string` (the writer's documented
//! promise); a refused text gives a `Config` error (syntax, unknown key,
//! type) or an `InvalidParameter` error (range), never another kind.
#![no_main]

use libfuzzer_sys::fuzz_target;
use twmr_core::{CoreError, RobotParams};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match RobotParams::from_toml_str(text) {
        Ok(p) => {
            assert_eq!(p.validate(), Ok(()), "accepted an invalid set: {p:?}");
            let again = RobotParams::from_toml_str(&p.to_toml_string());
            assert_eq!(again, Ok(p), "no exact round trip");
        }
        Err(CoreError::Config { message }) => assert!(!message.is_empty()),
        Err(CoreError::InvalidParameter { .. }) => {}
        Err(e) => panic!("unexpected error kind: {e:?}"),
    }
});
