//! Request heads checked before hyper parses them, so that a malformed one gets a
//! problem+json answer like every other error.
//!
//! hyper answers a head it cannot parse by itself, with a bodiless 400, 414 or 431, and has no
//! hook to change that answer. So each connection reads through [`CheckedHeads`], which follows
//! the requests in the byte stream (each head, then its body by `Content-Length` or chunked
//! framing) and checks every head with hyper's own rules (httparse with hyper's 100 fields, the
//! method, the target as an `http::Uri`, `Transfer-Encoding` and `Content-Length` as hyper reads
//! them), only stricter in size. A head that fails is never given to hyper: in its place hyper
//! reads a stand-in request on which the connection ends, and [`Refusals`] tells the
//! connection's service to answer that request with the problem ([`answer`]). Answers keep
//! their order with pipelining, since hyper answers requests one by one.
//!
//! What it cannot follow (a chunk size or trailer it does not understand) it passes through
//! unchecked from there on: hyper then reads the rest exactly as it would have (and fails
//! that body, closing the connection).

use crate::error::ApiError;
use axum::http::StatusCode;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// Most bytes of one request head (request line and header fields); past it 431.
pub const MAX_HEAD_BYTES: usize = 64 << 10;
/// Most bytes of a request target; past it 414.
pub const MAX_TARGET_BYTES: usize = 16 << 10;
/// Most header fields of one request (hyper's own limit); past it 431.
pub const MAX_FIELDS: usize = 100;
/// Longest chunk-size or trailer line followed; a longer one is passed through to hyper.
const MAX_LINE: usize = 4 << 10;

/// The request that stands in for a refused head: hyper parses it, calls the service with it
/// and then closes the connection.
const STAND_IN: &[u8] = b"GET /problems/bad-request HTTP/1.1\r\nhost: refused\r\nconnection: close\r\n\r\n";

/// What a connection's reader refused, for its service: the index of the request that stands
/// in for it and the answer it gets.
#[derive(Default)]
pub struct Refusals {
    refused: Mutex<Option<(u64, ApiError)>>,
    /// Requests the service has been called with on this connection.
    called: AtomicU64,
}

impl Refusals {
    /// Count a request the service is called with; the problem to answer it with if it is the
    /// stand-in for a refused head.
    pub fn on_request(&self) -> Option<ApiError> {
        let n = self.called.fetch_add(1, Ordering::Relaxed);
        let mut refused = self.refused.lock().unwrap();
        match refused.as_ref() {
            Some((at, _)) if *at == n => refused.take().map(|(_, e)| e),
            _ => None,
        }
    }
}

/// The answer to a refused head: its problem, and the connection closed after it.
pub fn answer(problem: ApiError) -> axum::response::Response {
    use axum::response::IntoResponse;
    let mut resp = problem.into_response();
    resp.headers_mut().insert(axum::http::header::CONNECTION, axum::http::HeaderValue::from_static("close"));
    resp
}

/// Where the reader is in the request stream.
#[derive(Clone, Copy, Debug, PartialEq)]
enum At {
    /// At the start of a head (or inside one not complete yet).
    Head,
    /// Inside a body of known length: bytes left.
    Body(u64),
    /// At a chunk-size line.
    ChunkSize,
    /// Inside a chunk: bytes left, its CRLF counted (hyper checks the CRLF itself).
    Chunk(u64),
    /// At a trailer line (or the empty line that ends a chunked body).
    Trailer,
    /// Everything from here on goes to hyper unchecked.
    Through,
    /// A head was refused: hyper has the stand-in request, then the end of the stream.
    Ended,
}

/// A connection read through the request checker; writes go straight through.
pub struct CheckedHeads<T> {
    inner: T,
    at: At,
    /// Bytes read and not yet given to hyper; the first `ready` of them are checked.
    held: Vec<u8>,
    ready: usize,
    /// Heads given to hyper so far (the index the next one will have at the service).
    heads: u64,
    /// Bytes of the current head already looked at for its end.
    scanned: usize,
    eof: bool,
    refusals: Arc<Refusals>,
}

impl<T> CheckedHeads<T> {
    pub fn new(inner: T, refusals: Arc<Refusals>) -> Self {
        CheckedHeads { inner, at: At::Head, held: Vec::new(), ready: 0, heads: 0, scanned: 0, eof: false, refusals }
    }

    pub fn get_ref(&self) -> &T {
        &self.inner
    }

    /// Check as much of the held bytes as can be, moving `ready` on; false when more bytes
    /// are needed to go on.
    fn advance(&mut self) -> bool {
        let rest = &self.held[self.ready..];
        if rest.is_empty() {
            return false;
        }
        match self.at {
            At::Through => {
                self.ready = self.held.len();
                true
            }
            At::Ended => false,
            At::Body(n) => {
                let take = (rest.len() as u64).min(n);
                self.ready += take as usize;
                self.at = if take == n { At::Head } else { At::Body(n - take) };
                true
            }
            At::Chunk(n) => {
                let take = (rest.len() as u64).min(n);
                self.ready += take as usize;
                self.at = if take == n { At::ChunkSize } else { At::Chunk(n - take) };
                true
            }
            At::ChunkSize => match httparse::parse_chunk_size(rest) {
                Ok(httparse::Status::Complete((len, 0))) => {
                    self.ready += len;
                    self.at = At::Trailer;
                    true
                }
                Ok(httparse::Status::Complete((len, size))) => {
                    self.ready += len;
                    self.at = At::Chunk(size.saturating_add(2));
                    true
                }
                Ok(httparse::Status::Partial) if rest.len() <= MAX_LINE => false,
                _ => {
                    self.at = At::Through;
                    true
                }
            },
            At::Trailer => match rest.windows(2).position(|w| w == b"\r\n") {
                Some(0) => {
                    self.ready += 2;
                    self.at = At::Head;
                    true
                }
                Some(end) if end <= MAX_LINE => {
                    self.ready += end + 2;
                    true
                }
                None if rest.len() <= MAX_LINE => false,
                _ => {
                    self.at = At::Through;
                    true
                }
            },
            At::Head => {
                // httparse decides at the end of a line (a bad one is refused at once, the
                // empty one ends the head): parse when a line has ended since, or the limit is
                // passed, not again for every piece of a dripped line. (At most 101 lines
                // parse: more fields are refused.)
                let from = self.scanned;
                self.scanned = rest.len();
                if rest.len() <= MAX_HEAD_BYTES && !rest[from..].contains(&b'\n') {
                    return false;
                }
                match check_head(rest) {
                    Checked::Partial => false,
                    Checked::Refused(problem) => {
                        *self.refusals.refused.lock().unwrap() = Some((self.heads, problem));
                        // The refused bytes, and all that follows them, are dropped.
                        self.held.truncate(self.ready);
                        self.held.extend_from_slice(STAND_IN);
                        self.ready = self.held.len();
                        self.scanned = 0;
                        self.at = At::Ended;
                        true
                    }
                    Checked::Head { len, next } => {
                        self.ready += len;
                        self.heads += 1;
                        self.scanned = 0;
                        self.at = next;
                        true
                    }
                }
            }
        }
    }
}

enum Checked {
    /// More bytes needed.
    Partial,
    /// A whole head of `len` bytes that hyper will take; what follows it.
    Head {
        len: usize,
        next: At,
    },
    Refused(ApiError),
}

fn refuse(status: StatusCode, detail: impl Into<String>) -> Checked {
    Checked::Refused(ApiError::BadHead { status, detail: detail.into() })
}

/// Check the head at the start of `bytes` with hyper's rules (see the module's account).
fn check_head(bytes: &[u8]) -> Checked {
    let mut fields = [httparse::EMPTY_HEADER; MAX_FIELDS];
    let mut req = httparse::Request::new(&mut fields);
    let len = match req.parse(bytes) {
        Ok(httparse::Status::Complete(len)) if len <= MAX_HEAD_BYTES => len,
        Ok(_) if bytes.len() > MAX_HEAD_BYTES => {
            return refuse(
                StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
                format!("the request head is longer than this server's limit of {MAX_HEAD_BYTES} bytes"),
            )
        }
        Ok(httparse::Status::Complete(_) | httparse::Status::Partial) => return Checked::Partial,
        Err(httparse::Error::TooManyHeaders) => {
            return refuse(
                StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
                format!("the request has more than {MAX_FIELDS} header fields"),
            )
        }
        Err(e) => {
            let part = match e {
                httparse::Error::Token if req.method.is_none() => "method",
                httparse::Error::Token => "target",
                httparse::Error::HeaderName => "header field name",
                httparse::Error::HeaderValue => "header field value",
                httparse::Error::Version => "HTTP version (HTTP/1.0 or HTTP/1.1)",
                _ => "request line or header fields",
            };
            return refuse(StatusCode::BAD_REQUEST, format!("malformed HTTP request: bad {part} ({e})"));
        }
    };
    let (Some(method), Some(target), Some(version)) = (req.method, req.path, req.version) else {
        return refuse(StatusCode::BAD_REQUEST, "malformed HTTP request line");
    };
    if target.len() > MAX_TARGET_BYTES {
        return refuse(
            StatusCode::URI_TOO_LONG,
            format!("the request target is {} bytes, over this server's limit of {MAX_TARGET_BYTES}", target.len()),
        );
    }
    if axum::http::Method::from_bytes(method.as_bytes()).is_err() {
        return refuse(StatusCode::BAD_REQUEST, "malformed HTTP request: bad method");
    }
    if axum::http::Uri::try_from(target).is_err() {
        return refuse(StatusCode::BAD_REQUEST, "malformed HTTP request: the target is not a URI");
    }
    // The body's framing, as hyper's server reads it (RFC 9112 §6.3).
    let http11 = version == 1;
    let (mut te, mut chunked, mut length) = (false, false, None::<u64>);
    for f in req.headers.iter() {
        if f.name.eq_ignore_ascii_case("transfer-encoding") {
            if !http11 {
                return refuse(StatusCode::BAD_REQUEST, "HTTP/1.0 cannot have Transfer-Encoding");
            }
            te = true;
            length = None;
            // (hyper reads the value only if it is visible ASCII, as `HeaderValue::to_str`.)
            let visible = f.value.iter().all(|b| *b == b'\t' || (0x20..0x7f).contains(b));
            chunked = visible
                && std::str::from_utf8(f.value)
                    .ok()
                    .and_then(|v| v.rsplit(',').next())
                    .is_some_and(|last| last.trim().eq_ignore_ascii_case("chunked"));
        } else if f.name.eq_ignore_ascii_case("content-length") {
            if te {
                continue;
            }
            let Some(n) = digits(f.value).filter(|n| *n <= u64::MAX - 2) else {
                return refuse(StatusCode::BAD_REQUEST, "Content-Length is not a number of bytes");
            };
            if length.is_some_and(|l| l != n) {
                return refuse(StatusCode::BAD_REQUEST, "Content-Length is given twice with different values");
            }
            length = Some(n);
        }
    }
    if te && !chunked {
        return refuse(StatusCode::BAD_REQUEST, "Transfer-Encoding must end with chunked");
    }
    // (An upgrade or a CONNECT reads its body like any request: this server answers neither
    // with 101 or a tunnel, so hyper goes on reading requests after it.)
    let next = if chunked {
        At::ChunkSize
    } else {
        match length {
            Some(n) if n > 0 => At::Body(n),
            _ => At::Head,
        }
    };
    Checked::Head { len, next }
}

/// A Content-Length value as hyper reads it: ASCII digits only, no sign, no overflow.
fn digits(v: &[u8]) -> Option<u64> {
    if v.is_empty() {
        return None;
    }
    v.iter().try_fold(0u64, |n, b| match b {
        b'0'..=b'9' => n.checked_mul(10)?.checked_add(u64::from(b - b'0')),
        _ => None,
    })
}

impl<T: AsyncRead + Unpin> AsyncRead for CheckedHeads<T> {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<std::io::Result<()>> {
        let me = &mut *self;
        loop {
            if me.ready > 0 {
                let n = me.ready.min(buf.remaining());
                buf.put_slice(&me.held[..n]);
                me.held.drain(..n);
                me.ready -= n;
                return Poll::Ready(Ok(()));
            }
            if me.advance() {
                continue;
            }
            if me.at == At::Ended {
                // hyper answers the stand-in and then closes the connection. Until then what
                // the client still sends is read and dropped, and its end not passed on (hyper
                // would take it for a hang-up and drop the answer).
                let mut scratch = [0u8; 8192];
                loop {
                    let mut read = ReadBuf::new(&mut scratch);
                    match Pin::new(&mut me.inner).poll_read(cx, &mut read) {
                        Poll::Ready(Ok(())) if !read.filled().is_empty() => continue,
                        Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
                        _ => return Poll::Pending,
                    }
                }
            }
            if me.eof {
                // The end of the stream; what is left goes to hyper unchecked (it closes a
                // connection that ends inside a head without answering).
                if !me.held.is_empty() {
                    me.at = At::Through;
                    continue;
                }
                return Poll::Ready(Ok(()));
            }
            let mut chunk = [0u8; 8192];
            let mut read = ReadBuf::new(&mut chunk);
            match Pin::new(&mut me.inner).poll_read(cx, &mut read) {
                Poll::Ready(Ok(())) if read.filled().is_empty() => me.eof = true,
                Poll::Ready(Ok(())) => me.held.extend_from_slice(read.filled()),
                Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
                Poll::Pending => return Poll::Pending,
            }
        }
    }
}

impl<T: AsyncWrite + Unpin> AsyncWrite for CheckedHeads<T> {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.inner).poll_write(cx, buf)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.inner).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// A connection's service: the stand-in for a refused head gets its problem, every other
/// request goes to `inner`.
pub struct Answering<S> {
    inner: S,
    refusals: Arc<Refusals>,
}

impl<S> Answering<S> {
    pub fn new(inner: S, refusals: Arc<Refusals>) -> Self {
        Answering { inner, refusals }
    }
}

impl<S, B> hyper::service::Service<hyper::Request<B>> for Answering<S>
where
    S: hyper::service::Service<hyper::Request<B>, Response = axum::response::Response>,
{
    type Response = axum::response::Response;
    type Error = S::Error;
    type Future = futures_util::future::Either<std::future::Ready<Result<Self::Response, S::Error>>, S::Future>;

    fn call(&self, req: hyper::Request<B>) -> Self::Future {
        match self.refusals.on_request() {
            Some(problem) => futures_util::future::Either::Left(std::future::ready(Ok(answer(problem)))),
            None => futures_util::future::Either::Right(self.inner.call(req)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokio::io::AsyncReadExt;

    /// A client's bytes, arriving in the given pieces.
    struct Pieces(std::collections::VecDeque<Vec<u8>>);

    impl AsyncRead for Pieces {
        fn poll_read(
            mut self: Pin<&mut Self>,
            _: &mut Context<'_>,
            buf: &mut ReadBuf<'_>,
        ) -> Poll<std::io::Result<()>> {
            if let Some(mut p) = self.0.pop_front() {
                let n = p.len().min(buf.remaining());
                buf.put_slice(&p[..n]);
                if n < p.len() {
                    self.0.push_front(p.split_off(n));
                }
            }
            Poll::Ready(Ok(()))
        }
    }

    /// What hyper reads of `input` sent in pieces of `piece` bytes, and the refused
    /// request's index and status, if one was.
    fn through(input: &[u8], piece: usize) -> (Vec<u8>, Option<(u64, StatusCode)>) {
        let refusals = Arc::new(Refusals::default());
        let pieces = input.chunks(piece).map(<[u8]>::to_vec).collect();
        let mut checked = CheckedHeads::new(Pieces(pieces), refusals.clone());
        // Read until the end, or until it waits (after a refusal it waits for hyper to close).
        let mut out = Vec::new();
        let mut cx = Context::from_waker(std::task::Waker::noop());
        loop {
            let mut chunk = [0u8; 1000];
            let mut buf = ReadBuf::new(&mut chunk);
            match Pin::new(&mut checked).poll_read(&mut cx, &mut buf) {
                Poll::Ready(Ok(())) if !buf.filled().is_empty() => out.extend_from_slice(buf.filled()),
                Poll::Ready(Ok(())) | Poll::Pending => break,
                Poll::Ready(Err(e)) => panic!("{e}"),
            }
        }
        let refused = refusals.refused.lock().unwrap().as_ref().map(|(i, e)| match e {
            ApiError::BadHead { status, .. } => (*i, *status),
            e => panic!("{e:?}"),
        });
        (out, refused)
    }

    const GOOD: &[u8] =
        b"POST /api/runs HTTP/1.1\r\nHost: a\r\nContent-Length: 27\r\n\r\nGARBAGE / HTTP/9\r\n\r\n{\"x\":1}\
        POST /api/batches HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip, chunked\r\n\r\n\
        5;ext=1\r\nNOT A\r\n3\r\nA\r\n\r\n0\r\nTrailer: t\r\n\r\n\
        GET /api/health HTTP/1.0\r\n\r\n";

    #[test]
    fn good_requests_pass_unchanged_however_they_are_cut() {
        for piece in [1, 2, 3, 7, 64, 4096] {
            assert_eq!(through(GOOD, piece), (GOOD.to_vec(), None), "pieces of {piece} bytes");
        }
    }

    #[test]
    fn a_bad_head_after_good_requests_is_replaced_by_the_stand_in() {
        let mut input = GOOD.to_vec();
        input.extend_from_slice(b"GET /x HTTP/1.1\r\nBad Name: v\r\n\r\nGET / HTTP/1.1\r\n\r\n");
        for piece in [1, 5, 4096] {
            let mut want = GOOD.to_vec();
            want.extend_from_slice(STAND_IN);
            assert_eq!(through(&input, piece), (want, Some((3, StatusCode::BAD_REQUEST))), "pieces of {piece}");
        }
    }

    #[test]
    fn each_rule_of_the_parser_gets_its_status() {
        let long_target = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(MAX_TARGET_BYTES));
        let many = format!("GET / HTTP/1.1\r\n{}\r\n", "A: b\r\n".repeat(MAX_FIELDS + 1));
        let large = format!("GET / HTTP/1.1\r\nA: {}\r\n\r\n", "b".repeat(MAX_HEAD_BYTES));
        let endless = "a".repeat(MAX_HEAD_BYTES + 10);
        let cases: Vec<(&[u8], StatusCode)> = vec![
            (long_target.as_bytes(), StatusCode::URI_TOO_LONG),
            (many.as_bytes(), StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE),
            (large.as_bytes(), StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE),
            (endless.as_bytes(), StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE),
            (b"G@T / HTTP/1.1\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"GET / HTTP/2.0\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"GET /a\x7fb HTTP/1.1\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"GET http://[::1 HTTP/1.1\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"GET / HTTP/1.1\r\nA: b\x01c\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"POST / HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked, gzip\r\n\r\n", StatusCode::BAD_REQUEST),
            (b"POST / HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 3\r\n\r\nab", StatusCode::BAD_REQUEST),
            (b"POST / HTTP/1.1\r\nContent-Length: +2\r\n\r\nab", StatusCode::BAD_REQUEST),
            (b"POST / HTTP/1.1\r\nTransfer-Encoding: \xc3\xa9, chunked\r\n\r\n0\r\n\r\n", StatusCode::BAD_REQUEST),
            // A length read before Transfer-Encoding counts (hyper's order).
            (
                b"POST / HTTP/1.1\r\nContent-Length: x\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
                StatusCode::BAD_REQUEST,
            ),
        ];
        for (input, status) in cases {
            let shown = String::from_utf8_lossy(&input[..input.len().min(40)]).to_string();
            assert_eq!(through(input, 4096), (STAND_IN.to_vec(), Some((0, status))), "{shown:?}");
        }
        // As hyper reads them: equal lengths twice, and a length after Transfer-Encoding ignored.
        for ok in [
            &b"POST / HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 2\r\n\r\nab"[..],
            b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\nContent-Length: x\r\n\r\n0\r\n\r\n",
        ] {
            assert_eq!(through(ok, 3), (ok.to_vec(), None));
        }
    }

    /// hyper's own answers to `input`, sent whole to a server that reads each body and
    /// answers 204: their status lines.
    fn hyper_answers(input: &[u8]) -> Vec<String> {
        use http_body_util::BodyExt;
        use tokio::io::AsyncWriteExt;
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        rt.block_on(async {
            let (mut client, server) = tokio::io::duplex(1 << 20);
            let service = hyper::service::service_fn(|req: hyper::Request<hyper::body::Incoming>| async move {
                req.into_body()
                    .collect()
                    .await
                    .map(|_| hyper::Response::builder().status(204).body(String::new()).unwrap())
            });
            let served = tokio::spawn(
                hyper::server::conn::http1::Builder::new()
                    .half_close(true)
                    .serve_connection(hyper_util::rt::TokioIo::new(server), service),
            );
            client.write_all(input).await.unwrap();
            client.shutdown().await.unwrap();
            let mut out = Vec::new();
            client.read_to_end(&mut out).await.unwrap();
            let _ = served.await;
            String::from_utf8_lossy(&out).lines().filter(|l| l.starts_with("HTTP/1.")).map(str::to_string).collect()
        })
    }

    #[test]
    fn hyper_takes_what_passes_and_refuses_what_is_refused_for_its_form() {
        // The checker must never refuse a head hyper would take, or desynchronise from hyper.
        assert_eq!(
            hyper_answers(GOOD),
            ["HTTP/1.1 204 No Content", "HTTP/1.1 204 No Content", "HTTP/1.0 204 No Content"]
        );
        for bad in [
            &b"G@T / HTTP/1.1\r\n\r\n"[..],
            b"GET / HTTP/2.0\r\n\r\n",
            b"GET /a\x7fb HTTP/1.1\r\n\r\n",
            b"GET http://[::1 HTTP/1.1\r\n\r\n",
            b"GET / HTTP/1.1\r\nA: b\x01c\r\n\r\n",
            b"GET /x HTTP/1.1\r\nBad Name: v\r\n\r\n",
            b"POST / HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n",
            b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked, gzip\r\n\r\n",
            b"POST / HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 3\r\n\r\nab",
            b"POST / HTTP/1.1\r\nContent-Length: +2\r\n\r\nab",
            b"POST / HTTP/1.1\r\nContent-Length: x\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
            b"POST / HTTP/1.1\r\nTransfer-Encoding: \xc3\xa9, chunked\r\n\r\n0\r\n\r\n",
        ] {
            assert_eq!(through(bad, 4096).1.map(|r| r.1), Some(StatusCode::BAD_REQUEST));
            assert_eq!(hyper_answers(bad), vec!["HTTP/1.1 400 Bad Request"], "{:?}", String::from_utf8_lossy(bad));
        }
        let many = format!("GET / HTTP/1.1\r\n{}\r\n", "A: b\r\n".repeat(MAX_FIELDS + 1));
        assert_eq!(hyper_answers(many.as_bytes()), vec!["HTTP/1.1 431 Request Header Fields Too Large"]);
        for ok in [
            &b"POST / HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 2\r\n\r\nab"[..],
            b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\nContent-Length: x\r\n\r\n0\r\n\r\n",
        ] {
            assert_eq!(hyper_answers(ok), vec!["HTTP/1.1 204 No Content"]);
        }
    }

    #[test]
    fn what_it_cannot_follow_goes_through_unchecked() {
        // An unreadable chunk size: hyper reads it (and fails the body) as it would have.
        let input = b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\nG@T / HTTP/1.1\r\n\r\n";
        assert_eq!(through(input, 2), (input.to_vec(), None));
        // A bad line is refused when it ends, not only once the head does.
        assert_eq!(
            through(b"G@T / HTTP/1.1\r\nHost: a\r\n", 1),
            (STAND_IN.to_vec(), Some((0, StatusCode::BAD_REQUEST)))
        );
        // A head cut off by the end of the stream: hyper closes without an answer.
        assert_eq!(through(b"GET / HTTP/1.1\r\nHost", 4), (b"GET / HTTP/1.1\r\nHost".to_vec(), None));
    }

    #[test]
    fn the_stand_in_is_answered_once_at_its_index() {
        let r = Refusals::default();
        *r.refused.lock().unwrap() =
            Some((1, ApiError::BadHead { status: StatusCode::URI_TOO_LONG, detail: "x".into() }));
        assert!(r.on_request().is_none());
        assert!(matches!(r.on_request(), Some(ApiError::BadHead { status: StatusCode::URI_TOO_LONG, .. })));
        assert!(r.on_request().is_none());
        let resp = answer(ApiError::BadHead { status: StatusCode::URI_TOO_LONG, detail: "x".into() });
        assert_eq!(resp.status(), StatusCode::URI_TOO_LONG);
        assert_eq!(resp.headers()["content-type"], "application/problem+json");
        assert_eq!(resp.headers()["connection"], "close");
    }
}
