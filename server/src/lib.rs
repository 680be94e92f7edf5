//! RideLab's server and command line: the same wasm-core model, run natively.

pub mod app;
pub mod cli;
pub mod client;
pub mod config;
pub mod db;
pub mod error;
pub mod extract;
pub mod guard;
pub mod heads;
pub mod idempotency;
pub mod jobs;
pub mod limits;
pub mod routes;
pub mod serve;
pub mod source;
pub mod state;
