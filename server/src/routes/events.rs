//! Server-sent progress events, one stream shape for every job (batches, calibrations):
//! `progress` events while the job is active (at most every 100 ms), then one `end` with the
//! final state as soon as the job ends. The stream ends when the server shuts down, so a
//! watching client never holds the process. Each event's `id` is the job's position
//! ([`JobProgress::position`]): a client that reconnects with `Last-Event-ID` (as
//! `EventSource` does by itself) is sent nothing it has seen, only the next change or the end.

use crate::jobs::registry::JobProgress;
use crate::state::AppState;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use tokio::sync::watch;

/// The event stream of a job: its state now, then its changes while it is active. `rx` is the
/// job's channel, subscribed *before* `stored` was read (None: the job had ended, and its
/// stored state, written before it left the active set, is final); while there is one, the
/// first event is the channel's latest value, so an end in between is never missed.
pub fn progress_events<P: JobProgress>(
    st: &AppState,
    client: crate::client::Client,
    seen: LastEventId,
    stored: P,
    rx: Option<watch::Receiver<P>>,
) -> Response {
    let (first, rx) = match rx {
        Some(mut r) => {
            let now = r.borrow_and_update().clone();
            (now, Some(r))
        }
        None => (stored, None),
    };
    // Back after the end it saw: nothing more (204 tells EventSource to stop reconnecting).
    if first.finished() && seen.0.is_some_and(|s| s >= first.position()) {
        return axum::http::StatusCode::NO_CONTENT.into_response();
    }
    // Streams have a budget of their own (they hold a connection each for as long as the job
    // runs) and a lifetime.
    let hold = match st.streams.open(client) {
        Ok(hold) => hold,
        Err(e) => return e.into_response(),
    };
    let mut stop = st.shutdown.subscribe();
    let life = std::time::Duration::from_secs_f64(st.config.event_stream_secs);
    let stream = futures_util::StreamExt::take_until(stream(first, rx, seen.0), async move {
        tokio::select! {
            _ = stop.wait_for(|down| *down) => {}
            _ = tokio::time::sleep(life) => {}
        }
    });
    // The place is given back when the stream is dropped (ended, or its client gone).
    let stream = futures_util::StreamExt::map(stream, move |e| {
        let _held = &hold;
        e
    });
    Sse::new(stream).keep_alive(KeepAlive::default()).into_response()
}

/// Progress events are at most this often; the `end` is sent as soon as the job ends.
const PROGRESS_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);

/// The `Last-Event-ID` request header: the position of the last event a reconnecting client
/// saw (absent, or not a number: none).
pub struct LastEventId(pub Option<u64>);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for LastEventId {
    type Rejection = std::convert::Infallible;
    async fn from_request_parts(parts: &mut axum::http::request::Parts, _: &S) -> Result<Self, Self::Rejection> {
        let seen = parts.headers.get("last-event-id").and_then(|v| v.to_str().ok()).and_then(|v| v.trim().parse().ok());
        Ok(LastEventId(seen))
    }
}

fn stream<P: JobProgress>(
    first: P,
    rx: Option<watch::Receiver<P>>,
    seen: Option<u64>,
) -> impl futures_util::Stream<Item = Result<Event, std::convert::Infallible>> {
    // The last event is the `end`: the job's final state, or its last known one if the job
    // went away unfinished (its channel closed).
    let ev = |p: &P, last: bool| {
        let name = if last { "end" } else { "progress" };
        Event::default().event(name).id(p.position().to_string()).data(serde_json::to_string(p).unwrap_or_default())
    };
    // Progress a reconnected client has seen is not sent again; the end always is.
    let new = move |p: &P, fin: bool| fin || seen.is_none_or(|s| p.position() > s);
    let state = (Some(first), rx, false, tokio::time::Instant::now());
    futures_util::stream::unfold(state, move |(mut pending, mut rx, ended, last)| async move {
        if ended {
            return None;
        }
        loop {
            if let Some(p) = pending.take() {
                let fin = p.finished() || rx.is_none();
                if new(&p, fin) {
                    return Some((Ok(ev(&p, fin)), (None, rx, fin, tokio::time::Instant::now())));
                }
            }
            let r = rx.as_mut()?;
            // A change, then (unless it is the end) the rest of the interval since the last
            // event, cut short by the end: progress is throttled, the end never waits.
            let gone = r.changed().await.is_err();
            if !gone && !r.borrow().finished() {
                tokio::select! {
                    _ = tokio::time::sleep_until(last + PROGRESS_INTERVAL) => {}
                    _ = r.wait_for(|p| p.finished()) => {}
                }
            }
            let p = r.borrow_and_update().clone();
            // Closed during the wait too: this is the last event.
            let fin = p.finished() || gone || r.has_changed().is_err();
            if new(&p, fin) {
                return Some((Ok(ev(&p, fin)), (None, rx, fin, tokio::time::Instant::now())));
            }
            if fin {
                return None;
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use futures_util::StreamExt;
    use tokio::time::{Duration, Instant};

    #[derive(Clone, serde::Serialize)]
    struct Job {
        done: u32,
        finished: bool,
    }

    impl JobProgress for Job {
        fn finished(&self) -> bool {
            self.finished
        }
        fn status(&self) -> crate::db::Status {
            if self.finished {
                crate::db::Status::Done
            } else {
                crate::db::Status::Running
            }
        }
        fn done(&self) -> u64 {
            self.done as u64
        }
    }

    /// The events' names and when (since the start) each came, on tokio's paused clock.
    async fn watch(steps: Vec<(u64, Job)>) -> Vec<(String, Duration)> {
        watch_then(steps, false, None).await
    }

    /// As [`watch`]; with `drop` the job's sender goes away after its last step.
    async fn watch_then(steps: Vec<(u64, Job)>, drop: bool, seen: Option<u64>) -> Vec<(String, Duration)> {
        let (tx, rx) = watch::channel(Job { done: 0, finished: false });
        let t0 = Instant::now();
        tokio::spawn(async move {
            for (at_ms, job) in steps {
                tokio::time::sleep_until(t0 + Duration::from_millis(at_ms)).await;
                tx.send_replace(job);
            }
            if drop {
                return;
            }
            std::future::pending::<()>().await
        });
        let mut events = std::pin::pin!(stream(Job { done: 0, finished: false }, Some(rx), seen));
        let mut got = Vec::new();
        while let Some(e) = events.next().await {
            // An axum Event prints as its wire text, `event: end` for the last.
            let text = format!("{:?}", e.unwrap());
            let name = if text.contains("end") { "end" } else { "progress" };
            // With its id: `progress@5`.
            let id =
                text.split("id: ").nth(1).and_then(|t| t.split(|c: char| !c.is_ascii_digit()).next()).unwrap_or("");
            got.push((format!("{name}@{id}"), t0.elapsed()));
        }
        got
    }

    #[tokio::test(start_paused = true)]
    async fn the_end_comes_as_the_job_ends_and_progress_at_most_every_interval() {
        let job = |done, finished| Job { done, finished };
        // Progress at 10, 20, 30 ms; the end at 40 ms.
        let got = watch(vec![(10, job(1, false)), (20, job(2, false)), (30, job(3, false)), (40, job(4, true))]).await;
        let names: Vec<&str> = got.iter().map(|(n, _)| n.split('@').next().unwrap()).collect();
        assert_eq!(names, ["progress", "end"], "{got:?}");
        // The end at 40 ms, not after the 100-ms interval.
        assert_eq!(got[1].1, Duration::from_millis(40), "{got:?}");
        // Progress throttled: changes 10 ms apart after a quiet start give events 100 ms apart.
        let got =
            watch(vec![(10, job(1, false)), (20, job(2, false)), (150, job(3, false)), (400, job(4, true))]).await;
        let times: Vec<u128> = got.iter().map(|(_, t)| t.as_millis()).collect();
        assert_eq!(times, [0, 100, 200, 400], "{got:?}");
        // A job that goes away unfinished: its last state once, as the `end`, at once.
        let got = watch_then(vec![(10, job(1, false)), (20, job(2, false))], true, None).await;
        let names: Vec<&str> = got.iter().map(|(n, _)| n.split('@').next().unwrap()).collect();
        assert_eq!(names, ["progress", "end"], "{got:?}");
        assert_eq!(got[1].1, Duration::from_millis(20), "{got:?}");
    }

    #[tokio::test(start_paused = true)]
    async fn events_are_numbered_by_position_and_a_reconnected_client_gets_only_what_is_new() {
        let job = |done, finished| Job { done, finished };
        let steps = || vec![(10, job(1, false)), (20, job(2, false)), (150, job(3, false)), (400, job(4, true))];
        let got = watch(steps()).await;
        let ids: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        // Running (step 1) with 0, 2 (after the interval), 3 done; ended (step 2) with 4.
        assert_eq!(ids, ["progress@1", "progress@9", "progress@13", "end@18"], "{got:?}");
        // Back with `Last-Event-ID: 9`: the states up to 2 done are not sent again.
        let got = watch_then(steps(), false, Some(9)).await;
        let ids: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(ids, ["progress@13", "end@18"], "{got:?}");
        assert_eq!(got[0].1, Duration::from_millis(150), "the first new change, when it comes: {got:?}");
        // Having seen the end: the end again (a client that missed it learns the outcome).
        let got = watch_then(steps(), false, Some(18)).await;
        let ids: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(ids, ["end@18"], "{got:?}");
    }
}
