//! The application's shared state: configuration, the store, the batch manager, the run
//! queue and cache. Routes depend on this module, and the router (`app`) on the routes.

use crate::batches::BatchManager;
use crate::db::Db;
use std::sync::Arc;

/// Limits and sizes, each configurable (flags and environment variables of `ridelab serve`).
#[derive(Clone, Debug)]
pub struct Config {
    /// Largest request body, bytes.
    pub body_limit: usize,
    /// Most variants in one batch (after expanding a sweep).
    pub max_variants: usize,
    /// Most simulated seconds in one run request (duration × modes).
    pub max_run_seconds: f64,
    /// Most simulated seconds of batch work queued or running at once.
    pub max_queued_seconds: f64,
    /// Most plant steps (duration/dt, summed over modes) in one run request.
    pub max_run_steps: u64,
    /// Most output samples (duration/output_dt + 1, summed over modes) one run request returns.
    pub max_output_samples: u64,
    /// Most plant steps of one batch (all its variants and modes).
    pub max_queued_steps: u64,
    /// Batch worker threads (0: one per core).
    pub workers: usize,
    /// Hosts accepted in `Host` and `Origin` besides loopback names (`--allow-origin`).
    pub allowed_hosts: Vec<String>,
    /// Runs computing at once (0: one per core); more wait in the run queue.
    pub run_workers: usize,
    /// Most runs waiting for a slot; beyond it a run is refused with 429 and Retry-After.
    pub max_queued_runs: usize,
    /// Wall-clock limit of one run's computation, s (503 past it; the work is stopped).
    pub run_deadline_s: f64,
    /// Memory for the cache of run reports, bytes (0: no cache). Runs are deterministic, so
    /// a request equal to an earlier one (same resolved scenario, modes and options) is
    /// answered from the cache; concurrent equal requests share one computation.
    pub run_cache_bytes: u64,
    /// Time a whole request body may take to arrive, s, however slowly it is sent (408 past
    /// it; the gap between its pieces is the connection's body timeout).
    pub body_deadline_s: f64,
    /// Most event streams open at once (a budget of their own: streams cannot take every
    /// connection from API requests); beyond it a stream is refused with 429.
    pub max_event_streams: usize,
    /// Most event streams one client (IP address) may hold at once, within
    /// [`Config::max_event_streams`].
    pub max_event_streams_per_client: usize,
    /// Longest life of one event stream, s: then it ends (a client may open another).
    pub event_stream_secs: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            body_limit: 1 << 20,
            max_variants: 20_000,
            max_run_seconds: 600.0,
            max_queued_seconds: 200_000.0,
            max_run_steps: 3_000_000,
            max_output_samples: 1_000_000,
            max_queued_steps: 200_000_000,
            workers: 0,
            run_workers: 0,
            max_queued_runs: 64,
            run_deadline_s: 60.0,
            allowed_hosts: Vec::new(),
            run_cache_bytes: 64 << 20,
            body_deadline_s: 30.0,
            max_event_streams: 64,
            max_event_streams_per_client: 16,
            event_stream_secs: 3600.0,
        }
    }
}

#[derive(Clone)]
pub struct AppState {
    pub db: Db,
    pub config: Arc<Config>,
    pub batches: Arc<BatchManager>,
    /// Run reports by request key (see [`Config::run_cache_bytes`]).
    pub run_cache: RunCache,
    /// Each mode's part of a report by the inputs it depends on ([`Scenario::for_mode`]), so
    /// that a request differing from an earlier one in one controller re-runs that mode alone.
    ///
    /// [`Scenario::for_mode`]: ridelab_model::Scenario::for_mode
    pub part_cache: PartCache,
    /// The bounded queue single runs compute through.
    pub runs: Arc<crate::compute::RunQueue>,
    /// Search jobs (calibrations, tunings): one computes per batch worker at a time.
    pub searches: Arc<crate::searches::SearchManager>,
    /// Set to true when the server shuts down: event streams end.
    pub shutdown: Arc<tokio::sync::watch::Sender<bool>>,
    /// One permit per open event stream ([`Config::max_event_streams`]).
    pub streams: Arc<tokio::sync::Semaphore>,
    /// Open event streams by client ([`Config::max_event_streams_per_client`]).
    pub stream_clients: Arc<std::sync::Mutex<std::collections::HashMap<crate::extract::Client, usize>>>,
}

/// Cached run reports: the canonical request → the response body (shared, not copied, on a hit).
pub type RunCache = moka::future::Cache<String, axum::body::Bytes>;

/// Cached mode parts: (the mode's inputs, the mode, the options, the measured run) → the part.
pub type PartCache = moka::future::Cache<String, Arc<ridelab_model::sim::ModePart>>;

/// Bytes a part takes in memory, roughly: its series' samples, 8 bytes each.
fn part_weight(p: &ridelab_model::sim::ModePart) -> u32 {
    let samples: usize = p.result.series.as_ref().map_or(0, |s| s.columns().iter().map(|(_, v)| v.len()).sum());
    (512 + 8 * samples).try_into().unwrap_or(u32::MAX)
}

impl AppState {
    pub fn new(db: Db, config: Config) -> AppState {
        let batches = Arc::new(BatchManager::new(db.clone(), config.workers));
        let run_cache = moka::future::Cache::builder()
            .max_capacity(config.run_cache_bytes)
            .weigher(|k: &String, v: &axum::body::Bytes| (k.len() + v.len()).try_into().unwrap_or(u32::MAX))
            .build();
        // Half the report cache's budget again, for the parts.
        let part_cache = moka::future::Cache::builder()
            .max_capacity(config.run_cache_bytes / 2)
            .weigher(|k: &String, v: &Arc<ridelab_model::sim::ModePart>| {
                part_weight(v).saturating_add(k.len().try_into().unwrap_or(u32::MAX))
            })
            .build();
        let runs = Arc::new(crate::compute::RunQueue::new(
            config.run_workers,
            config.max_queued_runs,
            std::time::Duration::from_secs_f64(config.run_deadline_s),
        ));
        let searches = Arc::new(crate::searches::SearchManager::new(db.clone(), batches.workers()));
        let streams = Arc::new(tokio::sync::Semaphore::new(config.max_event_streams.max(1)));
        AppState {
            db,
            streams,
            stream_clients: Default::default(),
            config: Arc::new(config),
            batches,
            run_cache,
            part_cache,
            runs,
            searches,
            shutdown: Arc::new(tokio::sync::watch::channel(false).0),
        }
    }
}

/// A worker count from a flag: `n`, or one per core for 0.
pub fn workers_or_cores(n: usize) -> usize {
    if n == 0 {
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2)
    } else {
        n
    }
}
