//! `ridelab serve`: the web app at / and the API under /api.

use crate::app::{app, AppState, Config};
use crate::db::Db;
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Address to bind (loopback by default).
    #[arg(long, env = "RIDELAB_BIND", default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    /// SQLite database file (created and migrated on first start).
    #[arg(long, env = "RIDELAB_DB", default_value = "ridelab.db")]
    pub db: PathBuf,
    /// Folder of the web app's static files.
    #[arg(long, env = "RIDELAB_WEB", default_value = "web")]
    pub web: PathBuf,
    /// Largest request body, bytes.
    #[arg(long, env = "RIDELAB_BODY_LIMIT", default_value_t = 1 << 20)]
    pub body_limit: usize,
    /// Most variants in one batch.
    #[arg(long, env = "RIDELAB_MAX_VARIANTS", default_value_t = 20_000)]
    pub max_variants: usize,
    /// Most simulated seconds in one run request (duration × modes).
    #[arg(long, env = "RIDELAB_MAX_RUN_SECONDS", default_value_t = 600.0)]
    pub max_run_seconds: f64,
    /// Most plant steps in one run request (Σ over modes of duration/dt).
    #[arg(long, env = "RIDELAB_MAX_RUN_STEPS", default_value_t = 3_000_000)]
    pub max_run_steps: u64,
    /// Most output samples one run request returns (Σ over modes of duration/output_dt + 1, with series).
    #[arg(long, env = "RIDELAB_MAX_OUTPUT_SAMPLES", default_value_t = 1_000_000)]
    pub max_output_samples: u64,
    /// Most plant steps of batch work queued at once.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_STEPS", default_value_t = 200_000_000)]
    pub max_queued_steps: u64,
    /// Most simulated seconds of batch work queued at once.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_SECONDS", default_value_t = 200_000.0)]
    pub max_queued_seconds: f64,
    /// Batch worker threads (0: one per core).
    #[arg(long, env = "RIDELAB_WORKERS", default_value_t = 0)]
    pub workers: usize,
    /// A host (`name` or `name:port`) accepted in Host and Origin headers besides loopback
    /// names, for serving beyond this machine (repeatable; comma-separated in the variable).
    #[arg(long = "allow-origin", env = "RIDELAB_ALLOW_ORIGIN", value_delimiter = ',')]
    pub allow_origin: Vec<String>,
    /// Memory for cached run reports, MiB (0: no cache; runs are deterministic).
    #[arg(long, env = "RIDELAB_RUN_CACHE_MIB", default_value_t = 64)]
    pub run_cache_mib: u64,
}

impl ServeArgs {
    pub fn config(&self) -> Config {
        Config {
            body_limit: self.body_limit,
            max_variants: self.max_variants,
            max_run_seconds: self.max_run_seconds,
            max_queued_seconds: self.max_queued_seconds,
            max_run_steps: self.max_run_steps,
            max_output_samples: self.max_output_samples,
            max_queued_steps: self.max_queued_steps,
            workers: self.workers,
            allowed_hosts: self.allow_origin.clone(),
            run_cache_bytes: self.run_cache_mib << 20,
        }
    }
}

/// Start the server and block until Ctrl-C or SIGTERM; in-flight requests finish first.
pub fn serve_blocking(args: ServeArgs) -> Result<(), String> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,tower_http=info".into()),
        )
        .try_init()
        .ok();
    let db = Db::open(&args.db)?;
    let state = AppState::new(db, args.config());
    let rt = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    rt.block_on(async move {
        let listener =
            tokio::net::TcpListener::bind(args.bind).await.map_err(|e| format!("bind {}: {e}", args.bind))?;
        if !args.bind.ip().is_loopback() {
            tracing::warn!(
                "listening on {}, beyond this machine: the API has no authentication; requests must name an allowed host (--allow-origin {:?})",
                args.bind,
                args.allow_origin
            );
        }
        tracing::info!(
            "RideLab serving http://{}/ (database {}, web {})",
            listener.local_addr().map_err(|e| e.to_string())?,
            args.db.display(),
            args.web.display()
        );
        axum::serve(listener, app(state, Some(args.web)))
            .with_graceful_shutdown(shutdown_signal())
            .await
            .map_err(|e| e.to_string())
    })
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
    tracing::info!("shutting down: finishing in-flight requests");
}
