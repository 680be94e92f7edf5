//! Server-sent progress events, one stream shape for every job (batches, calibrations):
//! `progress` events while the job is active (at most every 100 ms), then one `end` with the
//! final state. The stream ends when the server shuts down, so a watching client never holds
//! the process.

use crate::state::AppState;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use tokio::sync::watch;

/// A job's progress as its events carry it.
pub trait JobProgress: Clone + Serialize + Send + Sync + 'static {
    /// Whether the job has ended (its last event is `end`).
    fn finished(&self) -> bool;
}

/// The event stream of a job: its state now, then its changes while it is active. `rx` is the
/// job's channel, subscribed *before* `stored` was read (None: the job had ended, and its
/// stored state, written before it left the active set, is final); while there is one, the
/// first event is the channel's latest value, so an end in between is never missed.
pub fn progress_events<P: JobProgress>(st: &AppState, stored: P, rx: Option<watch::Receiver<P>>) -> Response {
    let (first, rx) = match rx {
        Some(mut r) => {
            let now = r.borrow_and_update().clone();
            (now, Some(r))
        }
        None => (stored, None),
    };
    let mut stop = st.shutdown.subscribe();
    let stream = futures_util::StreamExt::take_until(stream(first, rx), async move {
        let _ = stop.wait_for(|down| *down).await;
    });
    Sse::new(stream).keep_alive(KeepAlive::default()).into_response()
}

fn stream<P: JobProgress>(
    first: P,
    rx: Option<watch::Receiver<P>>,
) -> impl futures_util::Stream<Item = Result<Event, std::convert::Infallible>> {
    let ev = |p: &P| {
        let name = if p.finished() { "end" } else { "progress" };
        Event::default().event(name).data(serde_json::to_string(p).unwrap_or_default())
    };
    futures_util::stream::unfold((Some(first), rx, false), move |(pending, mut rx, ended)| async move {
        if ended {
            return None;
        }
        if let Some(p) = pending {
            let fin = p.finished() || rx.is_none();
            return Some((Ok(ev(&p)), (None, rx, fin)));
        }
        let r = rx.as_mut()?;
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        let p = if r.changed().await.is_ok() { r.borrow_and_update().clone() } else { r.borrow().clone() };
        let fin = p.finished();
        Some((Ok(ev(&p)), (None, rx, fin)))
    })
}
