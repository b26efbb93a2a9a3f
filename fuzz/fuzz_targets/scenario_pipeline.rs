//! Raw scenario text through the whole pipeline (docs/fuzzing.md): parse, the
//! `#set PATH=VALUE` lines as `--set` overrides, validate, and a run of at most
//! `FUZZ_STEPS` steps; the oracle is `wallfollow_experiment::check`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use wallfollow_experiment::check::{FUZZ_STEPS, check_input};

fuzz_target!(|data: &[u8]| {
    // the CLI reads files as UTF-8 and rejects anything else before parsing
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Err(v) = check_input(text, FUZZ_STEPS) {
        panic!("oracle violated: {v}");
    }
});
