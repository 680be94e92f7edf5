//! `ridelab serve`: the web app at / and the API under /api.

use crate::app::{app, AppState, Config};
use crate::db::Db;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// The options of `ridelab serve`; their defaults are [`Config::default`]'s and
/// [`ConnectionLimits::default`]'s (one place).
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
    #[arg(long, env = "RIDELAB_BODY_LIMIT", default_value_t = Config::default().body_limit)]
    pub body_limit: usize,
    /// Most variants in one batch.
    #[arg(long, env = "RIDELAB_MAX_VARIANTS", default_value_t = Config::default().max_variants)]
    pub max_variants: usize,
    /// Most simulated seconds in one run request (duration × modes).
    #[arg(long, env = "RIDELAB_MAX_RUN_SECONDS", default_value_t = Config::default().max_run_seconds)]
    pub max_run_seconds: f64,
    /// Most plant steps in one run request (Σ over modes of duration/dt).
    #[arg(long, env = "RIDELAB_MAX_RUN_STEPS", default_value_t = Config::default().max_run_steps)]
    pub max_run_steps: u64,
    /// Most output samples one run request returns (Σ over modes of duration/output_dt + 1, with series).
    #[arg(long, env = "RIDELAB_MAX_OUTPUT_SAMPLES", default_value_t = Config::default().max_output_samples)]
    pub max_output_samples: u64,
    /// Most plant steps of batch work queued at once.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_STEPS", default_value_t = Config::default().max_queued_steps)]
    pub max_queued_steps: u64,
    /// Most simulated seconds of batch work queued at once.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_SECONDS", default_value_t = Config::default().max_queued_seconds)]
    pub max_queued_seconds: f64,
    /// Batch worker threads (0: one per core).
    #[arg(long, env = "RIDELAB_WORKERS", default_value_t = Config::default().workers)]
    pub workers: usize,
    /// Runs (`POST /api/runs`) computing at once (0: one per core).
    #[arg(long, env = "RIDELAB_RUN_WORKERS", default_value_t = Config::default().run_workers)]
    pub run_workers: usize,
    /// Most runs waiting for a free worker; beyond it a run gets 429 with Retry-After.
    #[arg(long, env = "RIDELAB_MAX_QUEUED_RUNS", default_value_t = Config::default().max_queued_runs)]
    pub max_queued_runs: usize,
    /// Wall-clock limit of one run's computation, s: past it the run is stopped and answered 503.
    #[arg(long, env = "RIDELAB_RUN_DEADLINE_SECS", default_value_t = Config::default().run_deadline_s, value_parser = positive_seconds)]
    pub run_deadline_secs: f64,
    /// A host (`name` or `name:port`) accepted in Host and Origin headers besides loopback
    /// names, for serving beyond this machine (repeatable; comma-separated in the variable).
    #[arg(long = "allow-origin", env = "RIDELAB_ALLOW_ORIGIN", value_delimiter = ',')]
    pub allow_origin: Vec<String>,
    /// Seconds a client has to send a request's headers, and the longest a keep-alive
    /// connection may sit idle between requests (slow or stalled clients are closed).
    #[arg(long, env = "RIDELAB_HEADER_TIMEOUT_SECS", default_value_t = ConnectionLimits::default().header_timeout.as_secs_f64(), value_parser = positive_seconds)]
    pub header_timeout_secs: f64,
    /// Seconds between two pieces of a request body before the request fails (408).
    #[arg(long, env = "RIDELAB_BODY_TIMEOUT_SECS", default_value_t = ConnectionLimits::default().body_timeout.as_secs_f64(), value_parser = positive_seconds)]
    pub body_timeout_secs: f64,
    /// Most open client connections; further clients wait in the kernel's accept queue.
    #[arg(long, env = "RIDELAB_MAX_CONNECTIONS", default_value_t = ConnectionLimits::default().max_connections)]
    pub max_connections: usize,
    /// On Ctrl-C or SIGTERM: seconds to let open requests finish before closing them (event
    /// streams end at once; running batches are marked `interrupted`).
    #[arg(long, env = "RIDELAB_SHUTDOWN_GRACE_SECS", default_value_t = ConnectionLimits::default().shutdown_grace.as_secs_f64(), value_parser = positive_seconds)]
    pub shutdown_grace_secs: f64,
    /// Memory for cached run reports, MiB (0: no cache; runs are deterministic).
    #[arg(long, env = "RIDELAB_RUN_CACHE_MIB", default_value_t = Config::default().run_cache_bytes >> 20)]
    pub run_cache_mib: u64,
    /// Seconds a whole request body may take to arrive (however it is dripped), then 408.
    #[arg(long, env = "RIDELAB_BODY_DEADLINE_SECS", default_value_t = Config::default().body_deadline_s, value_parser = positive_seconds)]
    pub body_deadline_secs: f64,
    /// Seconds an answer may wait for a client that does not read it; then the connection is
    /// dropped and the answer freed.
    #[arg(long, env = "RIDELAB_WRITE_TIMEOUT_SECS", default_value_t = ConnectionLimits::default().write_timeout.as_secs_f64(), value_parser = positive_seconds)]
    pub write_timeout_secs: f64,
    /// Most event streams open at once (their own budget, so that they cannot take the
    /// connections API requests need); beyond it 429.
    #[arg(long, env = "RIDELAB_MAX_EVENT_STREAMS", default_value_t = Config::default().max_event_streams)]
    pub max_event_streams: usize,
    /// Most event streams one client (IP address) may hold at once; beyond it 429.
    #[arg(long, env = "RIDELAB_MAX_EVENT_STREAMS_PER_CLIENT", default_value_t = Config::default().max_event_streams_per_client)]
    pub max_event_streams_per_client: usize,
    /// Longest life of one event stream, s (then it ends; a client may open another).
    #[arg(long, env = "RIDELAB_EVENT_STREAM_SECS", default_value_t = Config::default().event_stream_secs, value_parser = positive_seconds)]
    pub event_stream_secs: f64,
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e6 => Ok(v),
        Ok(_) => Err("must be a number of seconds > 0 and <= 1e6".into()),
        Err(e) => Err(e.to_string()),
    }
}

impl ServeArgs {
    pub fn connection_limits(&self) -> ConnectionLimits {
        ConnectionLimits {
            header_timeout: Duration::from_secs_f64(self.header_timeout_secs),
            body_timeout: Duration::from_secs_f64(self.body_timeout_secs),
            max_connections: self.max_connections.max(1),
            shutdown_grace: Duration::from_secs_f64(self.shutdown_grace_secs),
            write_timeout: Duration::from_secs_f64(self.write_timeout_secs),
        }
    }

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
            run_workers: self.run_workers,
            max_queued_runs: self.max_queued_runs,
            run_deadline_s: self.run_deadline_secs,
            allowed_hosts: self.allow_origin.clone(),
            run_cache_bytes: self.run_cache_mib << 20,
            body_deadline_s: self.body_deadline_secs,
            max_event_streams: self.max_event_streams,
            max_event_streams_per_client: self.max_event_streams_per_client,
            event_stream_secs: self.event_stream_secs,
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
    let served = rt.block_on(async move {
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
        let limits = args.connection_limits();
        let grace = limits.shutdown_grace;
        let shutdown = state.shutdown.clone();
        let (batches, searches) = (state.batches.clone(), state.searches.clone());
        serve_on(listener, app(state, Some(args.web)), limits, async move {
            shutdown_signal().await;
            // Event streams end now, so that their connections can close; jobs stop now (they
            // end `interrupted`), so that none outlives the grace.
            let _ = shutdown.send(true);
            batches.stop();
            searches.stop();
            // Each stores what it has done and its end before the process may exit (within
            // the grace; a run in hand looks at its cancel flag every few thousand steps).
            let ended = async {
                while !(batches.idle() && searches.idle()) {
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            };
            if tokio::time::timeout(grace, ended).await.is_err() {
                tracing::warn!("jobs still running {grace:?} after the stop; they are marked interrupted at the next start");
            }
        })
        .await
        .map_err(|e| e.to_string())
    });
    // Dropping a runtime waits for its blocking tasks without bound; runs are told to stop
    // when their requests are dropped, so this only bounds a straggler.
    rt.shutdown_timeout(Duration::from_secs(1));
    served
}

/// How the server treats connections (flags of `ridelab serve`).
#[derive(Clone, Debug)]
pub struct ConnectionLimits {
    /// Time to send a request's headers; also the longest idle time between two requests on
    /// a keep-alive connection.
    pub header_timeout: Duration,
    /// Longest gap while a request body arrives (408 past it).
    pub body_timeout: Duration,
    /// Most connections served at once.
    pub max_connections: usize,
    /// After the shutdown signal: time for open requests to finish.
    pub shutdown_grace: Duration,
    /// Time an answer's write may wait on a client that does not read (the connection is
    /// then dropped, and the answer with it).
    pub write_timeout: Duration,
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        ConnectionLimits {
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(10),
            max_connections: 512,
            shutdown_grace: Duration::from_secs(3),
            write_timeout: Duration::from_secs(30),
        }
    }
}

/// Serve `router` on `listener` (HTTP/1.1) until `shutdown` completes, then stop accepting,
/// let open requests finish for [`ConnectionLimits::shutdown_grace`] and return (connections
/// still open then are dropped with the runtime).
///
/// Unlike `axum::serve` this bounds what a slow or idle client can hold: headers must arrive
/// within `header_timeout` (hyper's timer; it also closes keep-alive connections idle that
/// long), a body may not stall longer than `body_timeout`, and at most `max_connections` are
/// open at once.
pub async fn serve_on(
    listener: tokio::net::TcpListener,
    router: axum::Router,
    limits: ConnectionLimits,
    shutdown: impl std::future::Future<Output = ()>,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let router = router.layer(tower_http::timeout::RequestBodyTimeoutLayer::new(limits.body_timeout));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let slots = Arc::new(tokio::sync::Semaphore::new(limits.max_connections));
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        let permit = tokio::select! {
            p = slots.clone().acquire_owned() => p.map_err(std::io::Error::other)?,
            _ = &mut shutdown => break,
        };
        let (stream, peer) = tokio::select! {
            a = listener.accept() => match a {
                Ok(accepted) => accepted,
                Err(e) => {
                    // Out of file descriptors and the like: back off instead of spinning.
                    tracing::warn!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = &mut shutdown => break,
        };
        let _ = stream.set_nodelay(true);
        // Each request knows its client (per-client shares of the queue and the streams).
        let service = hyper_util::service::TowerToHyperService::new(tower_http::add_extension::AddExtension::new(
            router.clone(),
            axum::extract::ConnectInfo(peer),
        ));
        let conn = hyper::server::conn::http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(limits.header_timeout)
            .serve_connection(TokioIo::new(WriteDeadline::new(stream, limits.write_timeout)), service);
        let conn = graceful.watch(conn);
        tokio::spawn(async move {
            if let Err(e) = conn.await {
                tracing::debug!("connection closed: {e}");
            }
            drop(permit);
        });
    }
    drop(listener);
    let open = graceful.count();
    tokio::select! {
        _ = graceful.shutdown() => tracing::info!("all connections closed"),
        _ = tokio::time::sleep(limits.shutdown_grace) => {
            tracing::warn!("closing the connections still open after {:?} (of {open})", limits.shutdown_grace)
        }
    }
    Ok(())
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

/// A connection whose writes may not stall longer than `limit`: a write the client does not
/// take (its receive window full, it does not read) fails with `TimedOut` once it has waited
/// that long, so the connection and the answer it holds are dropped. Progress resets it.
pub struct WriteDeadline<T> {
    inner: T,
    limit: Duration,
    stalled: Option<std::pin::Pin<Box<tokio::time::Sleep>>>,
}

impl<T> WriteDeadline<T> {
    pub fn new(inner: T, limit: Duration) -> Self {
        WriteDeadline { inner, limit, stalled: None }
    }

    /// A write's or a flush's outcome through the deadline: pending arms the timer (once) and
    /// fails once it has run out; progress disarms it.
    fn watch<R>(
        &mut self,
        cx: &mut std::task::Context<'_>,
        polled: std::task::Poll<std::io::Result<R>>,
    ) -> std::task::Poll<std::io::Result<R>> {
        use std::task::Poll;
        if polled.is_ready() {
            self.stalled = None;
            return polled;
        }
        let limit = self.limit;
        let timer = self.stalled.get_or_insert_with(|| Box::pin(tokio::time::sleep(limit)));
        match std::future::Future::poll(timer.as_mut(), cx) {
            Poll::Ready(()) => Poll::Ready(Err(std::io::Error::new(
                std::io::ErrorKind::TimedOut,
                "the client stopped reading the answer",
            ))),
            Poll::Pending => Poll::Pending,
        }
    }
}

impl<T: tokio::io::AsyncRead + Unpin> tokio::io::AsyncRead for WriteDeadline<T> {
    fn poll_read(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
        buf: &mut tokio::io::ReadBuf<'_>,
    ) -> std::task::Poll<std::io::Result<()>> {
        std::pin::Pin::new(&mut self.inner).poll_read(cx, buf)
    }
}

impl<T: tokio::io::AsyncWrite + Unpin> tokio::io::AsyncWrite for WriteDeadline<T> {
    fn poll_write(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
        buf: &[u8],
    ) -> std::task::Poll<std::io::Result<usize>> {
        let polled = std::pin::Pin::new(&mut self.inner).poll_write(cx, buf);
        self.watch(cx, polled)
    }

    fn poll_flush(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<std::io::Result<()>> {
        let polled = std::pin::Pin::new(&mut self.inner).poll_flush(cx);
        self.watch(cx, polled)
    }

    fn poll_shutdown(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<std::io::Result<()>> {
        std::pin::Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}
