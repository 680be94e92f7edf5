//! The application's shared state: configuration, the store, the batch manager, the run
//! queue and cache. Routes depend on this module, and the router (`app`) on the routes.

use crate::config::Config;
use crate::db::Db;
use crate::jobs::batch::BatchManager;
use std::sync::Arc;

#[derive(Clone)]
pub struct AppState {
    pub db: Db,
    pub config: Arc<Config>,
    pub batches: Arc<BatchManager>,
    /// The work budget every job books before it is accepted.
    pub budget: Arc<crate::jobs::budget::WorkBudget>,
    /// Run reports by request key (see [`Config::run_cache_bytes`]).
    pub run_cache: RunCache,
    /// Each mode's part of a report by the inputs it depends on ([`Scenario::for_mode`]), so
    /// that a request differing from an earlier one in one controller re-runs that mode alone.
    ///
    /// [`Scenario::for_mode`]: ridelab_model::Scenario::for_mode
    pub part_cache: PartCache,
    /// The bounded queue single runs compute through.
    pub runs: Arc<crate::jobs::compute::RunQueue>,
    /// Search jobs (calibrations, tunings): one computes per batch worker at a time.
    pub searches: Arc<crate::jobs::search::SearchManager>,
    /// Set to true when the server shuts down: event streams end.
    pub shutdown: Arc<tokio::sync::watch::Sender<bool>>,
    /// The event streams' budget ([`Config::max_event_streams`], per client
    /// [`Config::max_event_streams_per_client`]).
    pub streams: Arc<crate::jobs::streams::StreamBudget>,
    /// The open stepping sessions (routes::sessions).
    pub sessions: Arc<crate::jobs::sessions::Sessions>,
    /// The idempotency keys whose first request is being handled (client, key, path).
    pub idempotent: Arc<std::sync::Mutex<std::collections::HashSet<(String, String, String)>>>,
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
    /// Whether the part cache could keep `p` at all (one larger than it is evicted at once).
    pub fn part_fits(&self, p: &ridelab_model::sim::ModePart) -> bool {
        u64::from(part_weight(p)) <= self.config.run_cache_bytes / 2
    }

    pub fn new(db: Db, config: Config) -> AppState {
        let batches = Arc::new(BatchManager::new(db.clone(), config.workers));
        let budget = Arc::new(crate::jobs::budget::WorkBudget::new(config.max_queued_seconds));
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
        let runs = Arc::new(crate::jobs::compute::RunQueue::new(
            config.run_workers,
            config.max_queued_runs,
            std::time::Duration::from_secs_f64(config.run_deadline_s),
            config.max_answer_bytes,
        ));
        let searches = Arc::new(crate::jobs::search::SearchManager::new(db.clone(), batches.workers()));
        let streams = Arc::new(crate::jobs::streams::StreamBudget::new(
            config.max_event_streams,
            config.max_event_streams_per_client,
        ));
        AppState {
            db,
            streams,
            config: Arc::new(config),
            batches,
            budget,
            run_cache,
            part_cache,
            runs,
            searches,
            shutdown: Arc::new(tokio::sync::watch::channel(false).0),
            idempotent: Arc::default(),
            sessions: Arc::default(),
        }
    }
}
