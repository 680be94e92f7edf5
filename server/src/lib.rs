//! RideLab's server and command line: the same wasm-core model, run natively.

pub mod cli;
pub mod serve;
