//! The commands that read a recording (as rerun groups its `commands/mcap/`): `info` (what a
//! file holds), `inspect` (a recorded run's story and metrics, recomputed), `recover` (a
//! finished copy of a truncated file), `plot` (the paper's figures) and `export` (one CSV per
//! topic), and what they share
//! ([`look`]: the run's identity, status lines, byte counts, the warning about a damaged file).
//! None of them starts a process or touches shared memory.

pub(super) mod export;
pub(super) mod info;
pub(super) mod inspect;
mod look;
pub(super) mod plot;
pub(super) mod recover;
