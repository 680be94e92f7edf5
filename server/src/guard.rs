//! What a browser page of another site could send: refused.
//!
//! - The `Host` header must name this machine (a loopback name or address, any port) or a host
//!   allowed with `--allow-origin`: a DNS-rebinding page reaches the server under its own name.
//! - A state-changing request (POST, PUT, PATCH, DELETE) with an `Origin` must come from the
//!   same origin as its `Host` (or an allowed one): a cross-site form or `no-cors` fetch is a 403.
//! - A state-changing request with a body must say `Content-Type: application/json` (415
//!   otherwise): the content types a cross-site form can send without a preflight are refused.
//! - Every response carries `X-Content-Type-Options: nosniff`, `Referrer-Policy: no-referrer`
//!   and a frame-ancestors policy (no framing).

use crate::error::ApiError;
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, Method};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

/// Hosts (and origins' hosts) accepted besides loopback ones, `host` or `host:port`, lower case.
#[derive(Clone, Debug, Default)]
pub struct Allowed {
    pub hosts: Vec<String>,
}

/// Whether `authority` (`host[:port]`) names this machine's loopback interface.
fn is_loopback(authority: &str) -> bool {
    let host = match authority.strip_prefix('[') {
        Some(rest) => rest.split(']').next().unwrap_or(""),
        None => authority.rsplit_once(':').map_or(authority, |(h, _)| h),
    };
    host.eq_ignore_ascii_case("localhost") || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

impl Allowed {
    fn host_ok(&self, authority: &str) -> bool {
        let a = authority.to_ascii_lowercase();
        is_loopback(&a)
            || self.hosts.iter().any(|h| *h == a || a.rsplit_once(':').is_some_and(|(host, _)| host == h.as_str()))
    }
}

fn forbidden(what: String) -> Response {
    ApiError::Forbidden(what).into_response()
}

pub async fn guard(State(allowed): State<Arc<Allowed>>, req: Request, next: Next) -> Response {
    let host = req.headers().get(header::HOST).and_then(|h| h.to_str().ok()).map(str::to_string);
    if let Some(h) = &host {
        if !allowed.host_ok(h) {
            return forbidden(format!(
                "Host `{h}` is not this server's name (loopback names, or hosts allowed with --allow-origin)"
            ));
        }
    }
    let changes = matches!(*req.method(), Method::POST | Method::PUT | Method::PATCH | Method::DELETE);
    if changes {
        if let Some(origin) = req.headers().get(header::ORIGIN) {
            let o = origin.to_str().unwrap_or("").to_ascii_lowercase();
            let authority = o.strip_prefix("http://").or_else(|| o.strip_prefix("https://"));
            let same = match (authority, &host) {
                (Some(a), Some(h)) => a == h.to_ascii_lowercase(),
                (Some(a), None) => is_loopback(a),
                _ => false,
            };
            if !(same || authority.is_some_and(|a| allowed.hosts.iter().any(|h| h == a))) {
                return forbidden(format!("cross-origin request from `{o}` refused"));
            }
        }
        // A request without a body (no length, or 0, and not chunked) passes on to routing: a
        // method the route lacks is then a 405, and a handler that needs a body says 415.
        let has_body = req.headers().get(header::CONTENT_LENGTH).is_some_and(|l| l != "0")
            || req.headers().contains_key(header::TRANSFER_ENCODING);
        if has_body && req.uri().path().starts_with("/api/") {
            let ct = req.headers().get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("");
            let essence = ct.split(';').next().unwrap_or("").trim();
            if !essence.eq_ignore_ascii_case("application/json") {
                return ApiError::UnsupportedMediaType(if ct.is_empty() {
                    "a request body must be sent as `Content-Type: application/json`".into()
                } else {
                    format!("`Content-Type: {ct}` is not accepted: send application/json")
                })
                .into_response();
            }
        }
    }
    let mut resp = next.run(req).await;
    let h = resp.headers_mut();
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    h.insert(header::REFERRER_POLICY, HeaderValue::from_static("no-referrer"));
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("frame-ancestors 'none'; object-src 'none'; base-uri 'self'"),
    );
    resp
}

/// Whether the static file a request path names may be served from `root`: no segment may
/// start with `.` (dot-files such as `.git`, `.env`, and `..`), and no part of the path under
/// `root` may be a symbolic link (a link inside web/ could point anywhere on the machine).
pub fn static_path_ok(root: &std::path::Path, uri_path: &str) -> bool {
    let mut p = root.to_path_buf();
    for raw in uri_path.split('/').filter(|s| !s.is_empty()) {
        // Percent-decoded as the file server will decode it (`%2e%2e`, `%2F`).
        let seg = percent_encoding::percent_decode_str(raw).decode_utf8_lossy();
        if seg.starts_with('.') || seg.contains(['/', '\\', '\0']) {
            return false;
        }
        p.push(seg.as_ref());
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => return false,
            Ok(_) => {}
            // Missing: the file server answers 404 itself.
            Err(_) => return true,
        }
    }
    true
}

/// Middleware for the static files: a refused path is a 404, as if it did not exist, and the
/// file server's own errors (a missing file, a method other than GET or HEAD) are
/// problem+json like every other error the server writes.
pub async fn static_files(State(root): State<Arc<std::path::PathBuf>>, req: Request, next: Next) -> Response {
    use crate::error::ApiError;
    let (method, path) = (req.method().clone(), req.uri().path().to_string());
    if !static_path_ok(&root, &path) {
        return ApiError::NotFound(format!("file {path}")).into_response();
    }
    let res = next.run(req).await;
    match res.status() {
        axum::http::StatusCode::NOT_FOUND => ApiError::NotFound(format!("file {path}")).into_response(),
        axum::http::StatusCode::METHOD_NOT_ALLOWED => {
            let mut r =
                ApiError::MethodNotAllowed(format!("{method} is not allowed on {path} (files are read with GET)"))
                    .into_response();
            r.headers_mut().insert(axum::http::header::ALLOW, axum::http::HeaderValue::from_static("GET, HEAD"));
            r
        }
        _ => res,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_hosts_and_allowed_ones() {
        for h in ["127.0.0.1:8080", "localhost", "LOCALHOST:9", "[::1]:8080", "127.3.4.5"] {
            assert!(is_loopback(h), "{h}");
        }
        for h in ["evil.example", "evil.example:8080", "10.0.0.1:8080", "localhost.evil.example"] {
            assert!(!is_loopback(h), "{h}");
        }
        let a = Allowed { hosts: vec!["ridelab.lan".into()] };
        assert!(a.host_ok("ridelab.lan:8080") && a.host_ok("RideLab.lan") && !a.host_ok("evil.example"));
    }

    #[test]
    fn dot_files_and_symlinks_are_not_served() {
        let root = std::env::temp_dir().join(format!("ridelab-static-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("css")).unwrap();
        std::fs::write(root.join("index.html"), "x").unwrap();
        std::fs::write(root.join("css/app.css"), "x").unwrap();
        std::fs::write(root.join(".env"), "secret").unwrap();
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("/etc/passwd", root.join("passwd")).unwrap();
            std::os::unix::fs::symlink("/etc", root.join("etc")).unwrap();
            assert!(!static_path_ok(&root, "/passwd"));
            assert!(!static_path_ok(&root, "/etc/hostname"));
        }
        for ok in ["/", "/index.html", "/css/app.css", "/missing.js", "/css/"] {
            assert!(static_path_ok(&root, ok), "{ok}");
        }
        for bad in ["/.env", "/%2eenv", "/.git/config", "/css/../.env", "/css/%2e%2e/.env", "/a%2Fb"] {
            assert!(!static_path_ok(&root, bad), "{bad}");
        }
        let _ = std::fs::remove_dir_all(&root);
    }
}
