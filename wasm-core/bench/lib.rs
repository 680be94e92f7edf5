//! Nothing but the benchmarks: `cargo bench -p ridelab-bench --bench runs` (whole runs and
//! ensembles of the model), `--bench tune` (the auto-tuner) and `--bench charts` (the charts'
//! own work, without a canvas). A crate of its own so that criterion is not compiled by the
//! test builds (see Cargo.toml).
