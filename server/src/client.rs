//! Who a request comes from, for per-client shares of the server's budgets.

/// The client a request came from: the peer's IP address (the connection's, set by
/// `serve::serve_on`); None when the request did not come over a connection (tests
/// calling the router directly), which then counts as one client.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Client(pub Option<std::net::IpAddr>);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Client {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(parts: &mut axum::http::request::Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(Client(parts.extensions.get::<axum::extract::ConnectInfo<std::net::SocketAddr>>().map(|c| c.0.ip())))
    }
}

impl Client {
    /// What the store records as this client, writing with `quota` bytes at most.
    pub fn writer(&self, quota: u64) -> crate::db::Writer {
        crate::db::Writer { id: self.0.map(|ip| ip.to_string()).unwrap_or_default(), quota }
    }
}
