//! The work budget: simulated seconds of job work (batches, calibrations, tunings) queued or
//! running at once (`--max-queued-seconds`), booked before a job is accepted, of which one
//! client holds at most [`CLIENT_SHARE`]. A booking gives its seconds back when dropped.

use crate::client::Client;
use crate::error::{ApiError, ApiResult};
use std::sync::{Arc, Mutex};

/// The work budget's books: simulated seconds booked in all, and by client.
type Budget = (f64, std::collections::HashMap<Client, f64>);

/// What one job holds of the work budget ([`WorkBudget::reserve`]), and for whom; given
/// back when dropped, so that no path between the reservation and the job's end (an error,
/// a client that hangs up mid-request) can keep it.
#[derive(Debug)]
pub struct Booking {
    pub seconds: f64,
    pub client: Client,
    budget: Arc<Mutex<Budget>>,
}

impl Drop for Booking {
    fn drop(&mut self) {
        let mut q = self.budget.lock().unwrap();
        let (total, by_client) = &mut *q;
        *total = (*total - self.seconds).max(0.0);
        if let Some(mine) = by_client.get_mut(&self.client) {
            *mine -= self.seconds;
            if *mine <= 1e-9 {
                by_client.remove(&self.client);
            }
        }
    }
}

/// The share of the work budget one client (IP address) may hold at once: one client cannot
/// queue the whole of it and keep every other out.
pub const CLIENT_SHARE: f64 = 0.5;

/// Why a reservation was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refused {
    /// The budget is full.
    Full,
    /// The client holds its share ([`CLIENT_SHARE`]) already.
    Share,
}

/// The budget every job kind books on.
pub struct WorkBudget {
    /// Simulated seconds, in all.
    limit: f64,
    books: Arc<Mutex<Budget>>,
}

impl WorkBudget {
    pub fn new(limit: f64) -> WorkBudget {
        WorkBudget { limit, books: Default::default() }
    }

    /// Book `seconds` for `client`, of which one client may hold [`CLIENT_SHARE`] (a job
    /// larger than that share alone is let in while the client holds nothing else).
    pub fn book(&self, seconds: f64, client: Client) -> Result<Booking, Refused> {
        let mut q = self.books.lock().unwrap();
        let (total, by_client) = &mut *q;
        if *total + seconds > self.limit {
            return Err(Refused::Full);
        }
        let mine = by_client.entry(client).or_insert(0.0);
        if *mine > 0.0 && *mine + seconds > CLIENT_SHARE * self.limit {
            return Err(Refused::Share);
        }
        *total += seconds;
        *mine += seconds;
        Ok(Booking { seconds, client, budget: self.books.clone() })
    }

    /// [`WorkBudget::book`], refused as the API answers it: 429 with Retry-After.
    pub fn reserve(&self, seconds: f64, client: Client) -> ApiResult<Booking> {
        let limit = self.limit;
        self.book(seconds, client).map_err(|why| ApiError::Busy {
            detail: match why {
                Refused::Full => format!(
                    "the work queue is full ({limit} simulated seconds of batches, calibrations and tunings at most); retry when they finish"
                ),
                Refused::Share => format!(
                    "this client holds its share of the work queue ({:.0} of its {limit} simulated seconds); retry when its jobs finish",
                    CLIENT_SHARE * limit
                ),
            },
            retry_after_s: 5,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_booking_is_given_back_when_dropped_and_a_client_holds_half() {
        let m = WorkBudget::new(100.0);
        let (a, b) = (Client(None), Client(Some([127, 0, 0, 2].into())));
        let first = m.book(40.0, a).unwrap();
        assert_eq!(m.book(20.0, a).unwrap_err(), Refused::Share, "40 + 20 is past a's half");
        let other = m.book(50.0, b).unwrap();
        assert_eq!(m.book(20.0, b).unwrap_err(), Refused::Full, "90 + 20 is past the whole");
        // Dropped on any path (an error, a request cut off): given back.
        drop(first);
        drop(other);
        let all = m.book(100.0, a).expect("everything given back");
        assert_eq!(m.book(1.0, b).unwrap_err(), Refused::Full);
        drop(all);
        assert_eq!(m.books.lock().unwrap().0, 0.0);
        assert!(m.books.lock().unwrap().1.is_empty());
    }
}
