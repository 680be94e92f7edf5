//! `ridelab serve`: the web app at / and the API under /api.

use axum::{routing::get, Json, Router};
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Address to bind (loopback by default).
    #[arg(long, env = "RIDELAB_BIND", default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    /// Folder of the web app's static files.
    #[arg(long, env = "RIDELAB_WEB", default_value = "web")]
    pub web: PathBuf,
}

/// The router: API under /api, static files elsewhere.
pub fn app(web: PathBuf) -> Router {
    let api = Router::new().route("/health", get(health));
    Router::new()
        .nest("/api", api)
        .fallback_service(tower_http::services::ServeDir::new(web))
        .layer(tower_http::trace::TraceLayer::new_for_http())
}

async fn health() -> Json<serde_json::Value> {
    Json(serde_json::json!({
        "status": "ok",
        "version": env!("CARGO_PKG_VERSION"),
        "model_version": ridelab_core::MODEL_VERSION,
    }))
}

pub fn serve_blocking(args: ServeArgs) -> Result<(), String> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,tower_http=info".into()),
        )
        .try_init()
        .ok();
    let rt = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    rt.block_on(async move {
        let listener =
            tokio::net::TcpListener::bind(args.bind).await.map_err(|e| format!("bind {}: {e}", args.bind))?;
        tracing::info!("RideLab serving http://{}/", listener.local_addr().map_err(|e| e.to_string())?);
        axum::serve(listener, app(args.web))
            .with_graceful_shutdown(async {
                let _ = tokio::signal::ctrl_c().await;
            })
            .await
            .map_err(|e| e.to_string())
    })
}
