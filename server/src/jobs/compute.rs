//! The bounded compute queue for single runs (`POST /api/runs`): at most `workers` runs
//! compute at once, at most `max_waiting` wait for a slot, and anything beyond is refused at
//! once with 429 and `Retry-After` instead of piling threads onto the cores. A run whose
//! client goes away, or whose deadline passes, is told to stop
//! ([`ridelab_model::sim::run_cancellable`]) and frees its slot within a few milliseconds.
//!
//! Answers are bounded too: a run books its answer's bound in the answer budget before it
//! computes or assembles one ([`RunQueue::book`]), keeps what its answer takes, and gives
//! that back when the last holder of the answer's bytes lets go (sent, its connection
//! dropped, evicted from the cache); so clients that do not read cannot pile answers up in
//! memory, and runs wait for room instead.

use crate::client::Client;
use crate::error::ApiError;
use crate::jobs::budget::CLIENT_SHARE;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;

pub struct RunQueue {
    slots: Arc<Semaphore>,
    /// The answer budget, in KiB (a semaphore's permits; one booking takes at most u32::MAX).
    answers: Arc<Semaphore>,
    answers_kib: usize,
    workers: usize,
    max_waiting: usize,
    waiting: AtomicUsize,
    /// Runs waiting, by client: one client holds at most [`CLIENT_SHARE`] of the places.
    waiting_by_client: std::sync::Mutex<std::collections::HashMap<Client, usize>>,
    running: Arc<AtomicUsize>,
    deadline: Duration,
}

/// What `/api/health` reports of the queue.
#[derive(Clone, Copy, Debug, serde::Serialize, PartialEq, Eq)]
pub struct QueueState {
    pub running: usize,
    pub waiting: usize,
    pub workers: usize,
    pub max_waiting: usize,
    /// Bytes of run answers booked now (computing, or not yet read by their clients).
    pub answer_bytes_held: u64,
    /// The answer budget, bytes (`--max-answer-mib`).
    pub answer_bytes_max: u64,
}

/// A run's room in the answer budget, given back when dropped: with the answer's bytes, once
/// [`AnswerBooking::hold`] has tied it to them (the last of a cached or shared answer's
/// references gone: sent, its connection dropped, evicted).
pub struct AnswerBooking(tokio::sync::OwnedSemaphorePermit);

impl AnswerBooking {
    /// The answer as bytes that hold the booking, shrunk to what the answer takes. (The bound
    /// booked is an upper bound; an answer over it keeps the booking as it is.)
    pub fn hold(mut self, json: Vec<u8>) -> axum::body::Bytes {
        let kib = json.len().div_ceil(1024).max(1);
        let over = self.0.num_permits().saturating_sub(kib);
        if over > 0 {
            drop(self.0.split(over));
        }
        axum::body::Bytes::from_owner(Booked { json, _booking: self })
    }
}

/// An answer's bytes and their booking, freed together.
struct Booked {
    json: Vec<u8>,
    _booking: AnswerBooking,
}

impl AsRef<[u8]> for Booked {
    fn as_ref(&self) -> &[u8] {
        &self.json
    }
}

fn kib(bytes: u64) -> u32 {
    bytes.div_ceil(1024).max(1).try_into().unwrap_or(u32::MAX)
}

/// Sets the cancel flag when dropped: the handler's future is dropped when the client
/// disconnects or the deadline passes, and the blocking run then stops at its next check.
pub(crate) struct CancelOnDrop(pub(crate) Arc<AtomicBool>);

/// An answer's JSON being written on a blocking thread, given up at its next piece once
/// `cancel` is set (the request dropped: its client gone), so that an answer nobody will read
/// does not keep a core and its booking for the second or so a large one takes to write.
pub(crate) struct UnlessCancelled<'a> {
    pub bytes: Vec<u8>,
    pub cancel: &'a AtomicBool,
}

impl std::io::Write for UnlessCancelled<'_> {
    fn write(&mut self, piece: &[u8]) -> std::io::Result<usize> {
        if self.cancel.load(Ordering::Relaxed) {
            return Err(std::io::Error::other("the request was dropped: its client is gone"));
        }
        self.bytes.extend_from_slice(piece);
        Ok(piece.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Counts a computation as running for as long as it lives (on the blocking thread).
struct Running(Arc<AtomicUsize>);

impl Drop for Running {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A run's place in the wait: counted, in all and for its client, while it lives.
struct Waiting<'a> {
    queue: &'a RunQueue,
    client: Client,
}

impl Drop for Waiting<'_> {
    fn drop(&mut self) {
        self.queue.waiting.fetch_sub(1, Ordering::Relaxed);
        let mut by = self.queue.waiting_by_client.lock().unwrap();
        if let Some(n) = by.get_mut(&self.client) {
            *n -= 1;
            if *n == 0 {
                by.remove(&self.client);
            }
        }
    }
}

impl RunQueue {
    /// `workers` 0: one per core; `answer_bytes`: the answer budget.
    pub fn new(workers: usize, max_waiting: usize, deadline: Duration, answer_bytes: u64) -> RunQueue {
        let workers = crate::config::workers_or_cores(workers);
        let answers_kib = (answer_bytes / 1024).min(Semaphore::MAX_PERMITS as u64) as usize;
        RunQueue {
            slots: Arc::new(Semaphore::new(workers)),
            answers: Arc::new(Semaphore::new(answers_kib)),
            answers_kib,
            workers,
            max_waiting,
            waiting: AtomicUsize::new(0),
            waiting_by_client: Default::default(),
            running: Arc::new(AtomicUsize::new(0)),
            deadline,
        }
    }

    pub fn state(&self) -> QueueState {
        QueueState {
            running: self.running.load(Ordering::Relaxed),
            waiting: self.waiting.load(Ordering::Relaxed),
            workers: self.workers,
            max_waiting: self.max_waiting,
            answer_bytes_held: (self.answers_kib - self.answers.available_permits()) as u64 * 1024,
            answer_bytes_max: self.answers_kib as u64 * 1024,
        }
    }

    /// Whether an answer of at most `bytes` can ever be booked.
    pub fn answer_fits(&self, bytes: u64) -> bool {
        kib(bytes) as usize <= self.answers_kib
    }

    /// The places one client may hold in the wait: its share of them, at least one.
    fn client_places(&self) -> usize {
        ((CLIENT_SHARE * self.max_waiting as f64).floor() as usize).max(1)
    }

    /// Book room for an answer of at most `bytes` (see [`Self::answer_fits`]) for `client`: at
    /// once when there is room, else in the wait (a place of it, within the client's share)
    /// until there is, in the order asked.
    pub async fn book(&self, client: Client, bytes: u64) -> Result<AnswerBooking, ApiError> {
        if !self.answer_fits(bytes) {
            // The callers refuse such a request with the field to change; a booking larger
            // than the whole budget would wait for ever.
            return Err(ApiError::internal(format!("an answer of {bytes} bytes cannot fit the answer budget")));
        }
        let kib = kib(bytes);
        if let Ok(p) = self.answers.clone().try_acquire_many_owned(kib) {
            return Ok(AnswerBooking(p));
        }
        let _place = self.take_place(client)?;
        self.answers.clone().acquire_many_owned(kib).await.map(AnswerBooking).map_err(ApiError::internal)
    }

    /// A place in the wait for `client`, or 429 when the wait is full or the client holds its
    /// share of it.
    fn take_place(&self, client: Client) -> Result<Waiting<'_>, ApiError> {
        let mine = {
            let mut by = self.waiting_by_client.lock().unwrap();
            let n = by.entry(client).or_insert(0);
            *n += 1;
            *n - 1
        };
        let before = self.waiting.fetch_add(1, Ordering::Relaxed);
        let waiting = Waiting { queue: self, client };
        if before >= self.max_waiting {
            return Err(ApiError::Busy {
                detail: format!(
                    "{} runs are computing and {} waiting, this server's limit (--max-queued-runs {}); \
                     try again shortly",
                    self.workers, before, self.max_waiting
                ),
                retry_after_s: 1,
            });
        }
        if mine >= self.client_places() {
            return Err(ApiError::Busy {
                detail: format!(
                    "this client has {mine} runs waiting, its share of this server's {} places \
                     (--max-queued-runs); retry when they finish",
                    self.max_waiting
                ),
                retry_after_s: 1,
            });
        }
        Ok(waiting)
    }

    /// Run `work` for `client` on a blocking thread once a slot is free, giving it a flag that
    /// is set when this future is dropped (client gone) or the deadline passes. The deadline
    /// counts from the start of the computation, not from the wait. A client that holds its
    /// share of the wait already is refused (429), so that another still gets in.
    pub async fn run<T, F>(&self, client: Client, work: F) -> Result<T, ApiError>
    where
        T: Send + 'static,
        F: FnOnce(&AtomicBool) -> T + Send + 'static,
    {
        let permit = match self.slots.clone().try_acquire_owned() {
            Ok(p) => p,
            Err(_) => {
                let _place = self.take_place(client)?;
                self.slots.clone().acquire_owned().await.map_err(ApiError::internal)?
            }
        };
        let cancel = Arc::new(AtomicBool::new(false));
        let _guard = CancelOnDrop(cancel.clone());
        self.running.fetch_add(1, Ordering::Relaxed);
        let running = Running(self.running.clone());
        let flag = cancel.clone();
        let task = tokio::task::spawn_blocking(move || {
            // The slot and the count are held by the computation itself, so a cancelled run
            // keeps its slot until it has actually stopped.
            let _permit = permit;
            let _running = running;
            work(&flag)
        });
        match tokio::time::timeout(self.deadline, task).await {
            Ok(joined) => joined.map_err(ApiError::internal),
            Err(_) => Err(ApiError::Deadline(format!(
                "the run did not finish within this server's deadline of {} s (--run-deadline-secs); \
                 shorten sim.duration or raise sim.dt",
                self.deadline.as_secs_f64()
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_answer_stops_being_written_once_its_request_is_dropped() {
        let cancel = Arc::new(AtomicBool::new(false));
        let value: Vec<u64> = (0..1000).collect();
        let mut out = UnlessCancelled { bytes: Vec::new(), cancel: &cancel };
        serde_json::to_writer(&mut out, &value).unwrap();
        assert_eq!(out.bytes, serde_json::to_vec(&value).unwrap(), "written whole while wanted");
        // The request's future dropped: its guard sets the flag, the next piece fails.
        drop(CancelOnDrop(cancel.clone()));
        let mut out = UnlessCancelled { bytes: Vec::new(), cancel: &cancel };
        let e = serde_json::to_writer(&mut out, &value).unwrap_err();
        assert!(e.is_io() && e.to_string().contains("client is gone"), "{e}");
        assert!(out.bytes.is_empty());
    }
}
