//! Scenario tests: the shipped paper scenarios reproduce the paper's findings.
//! One integration-test binary for the crate (fast links on small machines).

mod convoy;
mod ir_leader;
mod logged;
mod non_finite;
mod oracle;
mod own_arenas;
mod paper;
mod walls_meet;
mod wire;
