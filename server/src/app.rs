//! The application: the router over the routes (state in [`crate::state`]; re-exported here).

use crate::routes;
use axum::Router;
use std::path::PathBuf;
use std::sync::Arc;

pub use crate::config::Config;
pub use crate::state::{AppState, RunCache};

/// The API routes (full paths), with unknown /api paths answered by a problem+json 404.
pub fn api(state: AppState) -> Router {
    let limit = state.config.body_limit;
    let allowed = guard_state(&state);
    routes::meta::table()
        .into_iter()
        .fold(Router::new(), |router, r| router.route(&r.path, r.handler))
        .route("/api/{*rest}", axum::routing::any(routes::meta::not_found))
        .method_not_allowed_fallback(routes::meta::method_not_allowed)
        .layer(axum::extract::DefaultBodyLimit::max(limit))
        .layer(axum::middleware::from_fn_with_state(state.config.clone(), crate::extract::body_deadline))
        .layer(axum::middleware::from_fn_with_state(allowed, crate::guard::guard))
        .with_state(state)
}

fn guard_state(state: &AppState) -> Arc<crate::guard::Allowed> {
    Arc::new(crate::guard::Allowed {
        hosts: state.config.allowed_hosts.iter().map(|h| h.to_ascii_lowercase()).collect(),
    })
}

/// The whole app: the API under /api, the web app's static files elsewhere.
pub fn app(state: AppState, web: Option<PathBuf>) -> Router {
    let allowed = guard_state(&state);
    // A short share link opens the page on its settings.
    let links = Router::new().route("/l/{code}", axum::routing::get(routes::links::open)).with_state(state.clone());
    let router = match web {
        Some(dir) => {
            let files = Router::new()
                .fallback_service(tower_http::services::ServeDir::new(&dir))
                .layer(axum::middleware::from_fn_with_state(Arc::new(dir), crate::guard::static_files));
            api(state).merge(links).fallback_service(files)
        }
        None => api(state).merge(links).fallback(routes::meta::not_found),
    };
    router.layer(axum::middleware::from_fn_with_state(allowed, crate::guard::guard)).layer(
        tower_http::trace::TraceLayer::new_for_http()
            .make_span_with(tower_http::trace::DefaultMakeSpan::new().level(tracing::Level::INFO))
            .on_response(tower_http::trace::DefaultOnResponse::new().level(tracing::Level::INFO)),
    )
}
