//! An HTTP/1.1 client for the server's tests and the load benchmark (`examples/loadtest.rs`),
//! on hyper's client; not part of the server.
//!
//! [`Client`] keeps its connection open between requests (keep-alive), as a browser or a
//! harness would; [`request`] is a one-off request on a fresh connection.

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::client::legacy::connect::HttpConnector;
use hyper_util::rt::TokioExecutor;
use std::net::SocketAddr;

/// A client of one server, reusing its connections.
#[derive(Clone)]
pub struct Client {
    addr: SocketAddr,
    inner: hyper_util::client::legacy::Client<HttpConnector, Full<Bytes>>,
}

impl Client {
    pub fn new(addr: SocketAddr) -> Client {
        Client { addr, inner: hyper_util::client::legacy::Client::builder(TokioExecutor::new()).build_http() }
    }

    /// Send one request; return the status code and the body.
    pub async fn request(&self, method: &str, path: &str, body: Option<&str>) -> std::io::Result<(u16, String)> {
        self.request_with_headers(method, path, body).await.map(|(s, _, b)| (s, b))
    }

    /// Send one request; return the status code, the response headers and the body.
    pub async fn request_with_headers(
        &self,
        method: &str,
        path: &str,
        body: Option<&str>,
    ) -> std::io::Result<(u16, hyper::HeaderMap, String)> {
        let req = hyper::Request::builder()
            .method(method)
            .uri(format!("http://{}{path}", self.addr))
            .header(hyper::header::CONTENT_TYPE, "application/json")
            .body(Full::new(Bytes::from(body.unwrap_or("").to_owned())))
            .map_err(std::io::Error::other)?;
        let resp = self.inner.request(req).await.map_err(std::io::Error::other)?;
        let status = resp.status().as_u16();
        let headers = resp.headers().clone();
        let bytes = resp.into_body().collect().await.map_err(std::io::Error::other)?.to_bytes();
        Ok((status, headers, String::from_utf8_lossy(&bytes).into_owned()))
    }
}

/// Send one request on a new connection; return the status code and the body.
pub async fn request(addr: SocketAddr, method: &str, path: &str, body: Option<&str>) -> std::io::Result<(u16, String)> {
    Client::new(addr).request(method, path, body).await
}
