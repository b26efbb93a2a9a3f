//! Campaign tests: sweeps of a shipped scenario give the same results.csv for any
//! number of jobs and any shard split, and resume without losing or duplicating runs.
//! One integration-test binary for the crate (fast links on small machines).

mod sweep;
