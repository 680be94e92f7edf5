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
        .layer(axum::middleware::from_fn_with_state(state.clone(), crate::idempotency::layer))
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
    let links = Router::new()
        .route("/l/{code}", axum::routing::get(routes::links::open))
        // The problem types' `type` URIs resolve to pages describing them.
        .route("/problems", axum::routing::get(routes::meta::problems))
        .route("/problems/{slug}", axum::routing::get(routes::meta::problem))
        .with_state(state.clone());
    let router = match web {
        Some(dir) => {
            let files = Router::new()
                .fallback_service(tower_http::services::ServeDir::new(&dir))
                .layer(axum::middleware::from_fn_with_state(Arc::new(dir), crate::guard::static_files));
            api(state).merge(links).fallback_service(files)
        }
        None => api(state).merge(links).fallback(routes::meta::not_found),
    };
    with_request_ids(router.layer(axum::middleware::from_fn_with_state(allowed, crate::guard::guard)))
}

/// Every request gets an `X-Request-Id`: the client's own if it sent one, else a new UUID; it
/// is answered back and logged with the request's line, so a harness's failure can be found
/// in the server's log.
fn with_request_ids(router: Router) -> Router {
    use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
    let header = axum::http::HeaderName::from_static("x-request-id");
    let span = |req: &axum::http::Request<axum::body::Body>| {
        let id = req.headers().get("x-request-id").and_then(|v| v.to_str().ok()).unwrap_or("");
        tracing::info_span!("request", method = %req.method(), uri = %req.uri(), request_id = %id)
    };
    router
        .layer(
            tower_http::trace::TraceLayer::new_for_http()
                .make_span_with(span)
                .on_response(tower_http::trace::DefaultOnResponse::new().level(tracing::Level::INFO)),
        )
        .layer(PropagateRequestIdLayer::new(header.clone()))
        .layer(SetRequestIdLayer::new(header, MakeRequestUuid))
}
