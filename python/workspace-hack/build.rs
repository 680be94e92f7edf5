//! Empty: it makes the crate's build dependencies (syn's features for the host graph) count.
fn main() {}
