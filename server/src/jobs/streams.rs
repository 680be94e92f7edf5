//! The event streams' budget: streams hold a connection each for as long as their job runs,
//! so they have a budget of their own (`--max-event-streams`), of which one client (IP address)
//! holds at most `--max-event-streams-per-client`; API requests keep the rest.

use crate::client::Client;
use crate::error::{ApiError, ApiResult};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

pub struct StreamBudget {
    permits: Arc<tokio::sync::Semaphore>,
    total: usize,
    per_client: usize,
    by_client: Arc<Mutex<HashMap<Client, usize>>>,
}

/// One open stream's place in the budget, given back when dropped (the stream ended or its
/// client went away).
pub struct StreamHold {
    _permit: tokio::sync::OwnedSemaphorePermit,
    client: Client,
    by_client: Arc<Mutex<HashMap<Client, usize>>>,
}

impl StreamBudget {
    pub fn new(total: usize, per_client: usize) -> StreamBudget {
        let total = total.max(1);
        StreamBudget {
            permits: Arc::new(tokio::sync::Semaphore::new(total)),
            total,
            per_client,
            by_client: Default::default(),
        }
    }

    /// A place for a stream of `client`: 429 with Retry-After when the client holds its share
    /// or every place is taken.
    pub fn open(&self, client: Client) -> ApiResult<StreamHold> {
        let busy = |detail: String| ApiError::Busy { detail, retry_after_s: 5 };
        let mut open = self.by_client.lock().unwrap();
        let n = open.entry(client).or_insert(0);
        if *n >= self.per_client {
            return Err(busy(format!(
                "this client has {} event streams open, its limit; poll the job's GET instead, or close one",
                self.per_client
            )));
        }
        let Ok(permit) = self.permits.clone().try_acquire_owned() else {
            if *n == 0 {
                open.remove(&client);
            }
            return Err(busy(format!(
                "{} event streams are open, this server's limit; poll the job's GET instead, or retry",
                self.total
            )));
        };
        *n += 1;
        Ok(StreamHold { _permit: permit, client, by_client: self.by_client.clone() })
    }
}

impl Drop for StreamHold {
    fn drop(&mut self) {
        let mut open = self.by_client.lock().unwrap();
        if let Some(n) = open.get_mut(&self.client) {
            *n -= 1;
            if *n == 0 {
                open.remove(&self.client);
            }
        }
    }
}
