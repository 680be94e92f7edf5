//! RideLab's server and command line: the same wasm-core model, run natively.

pub mod app;
pub mod batches;
pub mod cli;
pub mod compute;
pub mod db;
pub mod error;
pub mod extract;
pub mod guard;
pub mod jobs;
pub mod limits;
pub mod routes;
pub mod searches;
pub mod serve;
pub mod state;
