//! `ridelab serve`: the web app at / and the API under /api.

use crate::app::{app, AppState};
pub use crate::config::{Config, ConnectionLimits};
use crate::db::Db;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// The options of `ridelab serve`: where it listens and what it serves, then the API's limits
/// ([`Config`]) and the connections' ([`ConnectionLimits`]), each declared once.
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
    #[command(flatten)]
    pub config: Config,
    #[command(flatten)]
    pub connection: ConnectionLimits,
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
    let state = AppState::new(db, args.config.clone());
    let rt = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    let served = rt.block_on(async move {
        let listener =
            tokio::net::TcpListener::bind(args.bind).await.map_err(|e| format!("bind {}: {e}", args.bind))?;
        if !args.bind.ip().is_loopback() {
            tracing::warn!(
                "listening on {}, beyond this machine: the API has no authentication; requests must name an allowed host (--allow-origin {:?})",
                args.bind,
                args.config.allowed_hosts
            );
        }
        tracing::info!(
            "RideLab serving http://{}/ (database {}, web {})",
            listener.local_addr().map_err(|e| e.to_string())?,
            args.db.display(),
            args.web.display()
        );
        let limits = args.connection.clone();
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
        // A head hyper's parser would refuse is answered with problem+json instead.
        let refusals = Arc::new(crate::heads::Refusals::default());
        let service = crate::heads::Answering::new(service, refusals.clone());
        let io = crate::heads::CheckedHeads::new(WriteDeadline::new(stream, limits.write_timeout), refusals);
        let conn = hyper::server::conn::http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(limits.header_timeout)
            .serve_connection(TokioIo::new(io), service);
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
