//! The server's settings, declared once: each field is a flag of `ridelab serve` and an
//! environment variable, with its default here and nowhere else ([`Config::default`] parses
//! an empty command line). Adding a setting is adding a field.

use clap::{Args, FromArgMatches};
use std::time::Duration;

/// Limits and sizes of the API (flags and environment variables of `ridelab serve`).
#[derive(Args, Clone, Debug)]
pub struct Config {
    /// Largest request body, bytes.
    #[arg(long, env = "RIDELAB_BODY_LIMIT", default_value_t = 1 << 20)]
    pub body_limit: usize,
    /// Most variants in one batch (after expanding a sweep).
    #[arg(long, env = "RIDELAB_MAX_VARIANTS", default_value_t = 20_000)]
    pub max_variants: usize,
    /// Most simulated seconds in one run request (duration × modes).
    #[arg(long, env = "RIDELAB_MAX_RUN_SECONDS", default_value_t = 600.0)]
    pub max_run_seconds: f64,
    /// Most plant steps in one run request (Σ over modes of duration/dt).
    #[arg(long, env = "RIDELAB_MAX_RUN_STEPS", default_value_t = 3_000_000)]
    pub max_run_steps: u64,
    /// Most output samples one run request returns (Σ over modes of duration/output_dt + 1,
    /// with series).
    #[arg(long, env = "RIDELAB_MAX_OUTPUT_SAMPLES", default_value_t = 1_000_000)]
    pub max_output_samples: u64,
    /// Most plant steps of one job (a batch's variants and modes, a calibration's or a
    /// tuning's evaluations, a robustness study's draws).
    #[arg(long, env = "RIDELAB_MAX_QUEUED_STEPS", default_value_t = 200_000_000)]
    pub max_queued_steps: u64,
    /// Most simulated seconds of job work (batches, calibrations, tunings) queued or running
    /// at once; one client holds at most half of it.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_SECONDS", default_value_t = 200_000.0)]
    pub max_queued_seconds: f64,
    /// Job worker threads (0: one per core).
    #[arg(long, env = "RIDELAB_WORKERS", default_value_t = 0)]
    pub workers: usize,
    /// Runs (`POST /api/runs`) computing at once (0: one per core); more wait in the run queue.
    #[arg(long, env = "RIDELAB_RUN_WORKERS", default_value_t = 0)]
    pub run_workers: usize,
    /// Most runs waiting for a free worker (one client holds at most half of the places);
    /// beyond it a run gets 429 with Retry-After.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_RUNS", default_value_t = 64)]
    pub max_queued_runs: usize,
    /// Wall-clock limit of one run's computation, s: past it the run is stopped and answered 503.
    #[arg(long = "run-deadline-secs", value_name = "SECS", env = "RIDELAB_RUN_DEADLINE_SECS", default_value_t = 60.0, value_parser = positive_seconds)]
    pub run_deadline_s: f64,
    /// A host (`name` or `name:port`) accepted in Host and Origin headers besides loopback
    /// names, for serving beyond this machine (repeatable; comma-separated in the variable).
    #[arg(long = "allow-origin", value_name = "HOST", env = "RIDELAB_ALLOW_ORIGIN", value_delimiter = ',')]
    pub allowed_hosts: Vec<String>,
    /// Memory for cached run reports, MiB (0: no cache; runs are deterministic, so a request
    /// equal to an earlier one is answered from the cache and equal concurrent ones share one
    /// computation). Held in bytes.
    #[arg(long = "run-cache-mib", value_name = "MIB", env = "RIDELAB_RUN_CACHE_MIB", default_value = "64", value_parser = mib_as_bytes)]
    pub run_cache_bytes: u64,
    /// Memory for run answers, MiB: computing, or waiting for their clients to read them. A
    /// run books its answer's bound (its series as numbers and as JSON) before it computes and
    /// gives back what the answer does not use; runs beyond it wait in the run queue, and one
    /// whose bound exceeds it all is refused (422). Held in bytes.
    #[arg(long = "max-answer-mib", value_name = "MIB", env = "RIDELAB_MAX_ANSWER_MIB", default_value = "1024", value_parser = mib_as_bytes)]
    pub max_answer_bytes: u64,
    /// Seconds a whole request body may take to arrive (however it is dripped), then 408; the
    /// gap between its pieces is the connection's body timeout.
    #[arg(long = "body-deadline-secs", value_name = "SECS", env = "RIDELAB_BODY_DEADLINE_SECS", default_value_t = 30.0, value_parser = positive_seconds)]
    pub body_deadline_s: f64,
    /// Most data one client (IP address) may store, MiB: its scenarios' revisions, its batches
    /// (their result rows booked at acceptance) and its calibrations and tunings; past it a write
    /// is refused with 507. Held in bytes.
    #[arg(long = "max-stored-mib-per-client", value_name = "MIB", env = "RIDELAB_MAX_STORED_MIB_PER_CLIENT", default_value = "256", value_parser = mib_as_bytes)]
    pub max_stored_bytes_per_client: u64,
    /// Most event streams open at once (their own budget, so that they cannot take the
    /// connections API requests need); beyond it 429.
    #[arg(long, env = "RIDELAB_MAX_EVENT_STREAMS", default_value_t = 64, value_parser = at_least_one)]
    pub max_event_streams: usize,
    /// Most event streams one client (IP address) may hold at once; beyond it 429.
    #[arg(long, env = "RIDELAB_MAX_EVENT_STREAMS_PER_CLIENT", default_value_t = 16)]
    pub max_event_streams_per_client: usize,
    /// Longest life of one event stream, s (then it ends; a client may open another).
    #[arg(long, env = "RIDELAB_EVENT_STREAM_SECS", default_value_t = 3600.0, value_parser = positive_seconds)]
    pub event_stream_secs: f64,
    /// Most stepping sessions open at once (a controller in the loop: each holds a plant in
    /// memory); beyond it 429.
    #[arg(long, env = "RIDELAB_MAX_SESSIONS", default_value_t = 16, value_parser = at_least_one)]
    pub max_sessions: usize,
    /// Seconds a stepping session may sit unused before it is closed (its plant freed).
    #[arg(long, env = "RIDELAB_SESSION_IDLE_SECS", default_value_t = 300.0, value_parser = positive_seconds)]
    pub session_idle_secs: f64,
}

/// How the server treats connections (flags of `ridelab serve`).
#[derive(Args, Clone, Debug)]
pub struct ConnectionLimits {
    /// Seconds a client has to send a request's headers, and the longest a keep-alive
    /// connection may sit idle between requests (slow or stalled clients are closed).
    #[arg(long = "header-timeout-secs", value_name = "SECS", env = "RIDELAB_HEADER_TIMEOUT_SECS", default_value = "10", value_parser = duration_secs)]
    pub header_timeout: Duration,
    /// Seconds between two pieces of a request body before the request fails (408).
    #[arg(long = "body-timeout-secs", value_name = "SECS", env = "RIDELAB_BODY_TIMEOUT_SECS", default_value = "10", value_parser = duration_secs)]
    pub body_timeout: Duration,
    /// Most open client connections; further clients wait in the kernel's accept queue.
    #[arg(long, env = "RIDELAB_MAX_CONNECTIONS", default_value_t = 512, value_parser = at_least_one)]
    pub max_connections: usize,
    /// On Ctrl-C or SIGTERM: seconds to let open requests finish before closing them (event
    /// streams end at once; running jobs are stopped and marked `interrupted`).
    #[arg(long = "shutdown-grace-secs", value_name = "SECS", env = "RIDELAB_SHUTDOWN_GRACE_SECS", default_value = "3", value_parser = duration_secs)]
    pub shutdown_grace: Duration,
    /// Seconds an answer may wait for a client that does not read it; then the connection is
    /// dropped and the answer freed.
    #[arg(long = "write-timeout-secs", value_name = "SECS", env = "RIDELAB_WRITE_TIMEOUT_SECS", default_value = "30", value_parser = duration_secs)]
    pub write_timeout: Duration,
}

/// The defaults of a group of flags: an empty command line parsed, environment variables
/// ignored (a default does not depend on where the process runs).
fn defaults<T: Args + FromArgMatches>() -> T {
    let cmd = T::augment_args(clap::Command::new("defaults")).mut_args(|a| a.env(None::<&str>));
    T::from_arg_matches(&cmd.get_matches_from(["defaults"])).expect("every flag has a default")
}

impl Default for Config {
    fn default() -> Self {
        defaults()
    }
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        defaults()
    }
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e6 => Ok(v),
        Ok(_) => Err("must be a number of seconds > 0 and <= 1e6".into()),
        Err(e) => Err(e.to_string()),
    }
}

fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        Ok(_) => Err("must be at least 1".into()),
        Err(e) => Err(e.to_string()),
    }
}

fn duration_secs(s: &str) -> Result<Duration, String> {
    positive_seconds(s).map(Duration::from_secs_f64)
}

fn mib_as_bytes(s: &str) -> Result<u64, String> {
    let mib: u64 = s.parse().map_err(|e| format!("{e}"))?;
    mib.checked_mul(1 << 20).ok_or_else(|| "too many MiB".into())
}

/// A worker count from a flag: `n`, or one per core for 0.
pub fn workers_or_cores(n: usize) -> usize {
    if n == 0 {
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2)
    } else {
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_the_flags_defaults() {
        let c = Config::default();
        assert_eq!(c.max_variants, 20_000);
        assert_eq!(c.run_cache_bytes, 64 << 20);
        assert_eq!(c.run_deadline_s, 60.0);
        assert!(c.allowed_hosts.is_empty());
        let l = ConnectionLimits::default();
        assert_eq!((l.header_timeout, l.max_connections), (Duration::from_secs(10), 512));
        // A flag given is read, a bad one refused with its rule.
        let cmd = Config::augment_args(clap::Command::new("serve"));
        let m = cmd
            .clone()
            .try_get_matches_from(["serve", "--run-cache-mib", "2", "--allow-origin", "a.lan,b.lan"])
            .unwrap();
        let c = Config::from_arg_matches(&m).unwrap();
        assert_eq!((c.run_cache_bytes, c.allowed_hosts.len()), (2 << 20, 2));
        let e = cmd.try_get_matches_from(["serve", "--run-deadline-secs", "0"]).unwrap_err().to_string();
        assert!(e.contains("must be a number of seconds > 0"), "{e}");
    }
}
