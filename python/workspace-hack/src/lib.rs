//! No code: the crate's manifest carries the test build's features into the Python
//! extension's build (see Cargo.toml).
