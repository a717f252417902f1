//! The parts of the parser fuzzer (`tests/fuzz_parsers.rs`).

pub(crate) mod corpus;
pub(crate) mod generate;
