//! Integration tests of the `wallfollow` binary: input errors (exit code 2, one
//! line naming the file, the field and the line, nothing written), successful runs
//! and their outputs, `--set` / `--seed` overrides, determinism across runs and
//! thread counts, `--help`, and end to end against the simulated e-puck2 (e2e).

mod common;

mod bad_input;
mod csv_names;
mod determinism;
mod e2e;
#[cfg(feature = "mcap")]
mod export;
mod fake_epuck;
mod help;
mod outputs;
mod overrides;
mod robot;
mod robust;
mod sim_link;
mod sweep;
mod view;
