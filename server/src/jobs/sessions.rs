//! Stepping sessions held open between requests (routes::sessions is their API): each a
//! plant and its bookkeeping, closed when unused too long.

use ridelab_model::sim::{Commander, Stepper};
use ridelab_model::{Metrics, Mode};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Who commands the valve in a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SessionMode {
    /// The harness: each step's command, V.
    #[default]
    External,
    /// No control: the valve closed (commands ignored).
    None,
    /// The built-in ARC (commands ignored).
    Arc,
    /// Passive ride control (commands ignored).
    Prc,
}

impl SessionMode {
    pub fn commander(self) -> Commander {
        match self {
            SessionMode::External => Commander::External,
            SessionMode::None => Commander::Builtin(Mode::None),
            SessionMode::Arc => Commander::Builtin(Mode::Arc),
            SessionMode::Prc => Commander::Builtin(Mode::Prc),
        }
    }
}

/// One open session.
pub struct Session {
    pub mode: SessionMode,
    pub stepper: Stepper,
    /// Commands taken.
    pub stepped: u64,
    /// The run's metrics, once it has ended.
    pub metrics: Option<Metrics>,
    pub used: Instant,
}

/// The open sessions.
#[derive(Default)]
pub struct Sessions {
    next: std::sync::atomic::AtomicI64,
    open: Mutex<HashMap<i64, Arc<Mutex<Session>>>>,
}

impl Sessions {
    /// Close the sessions unused for `idle` (their plants freed; one in use now is kept).
    pub fn sweep(&self, idle: Duration) {
        let mut open = self.open.lock().unwrap_or_else(|p| p.into_inner());
        open.retain(|_, s| s.try_lock().map_or(true, |s| s.used.elapsed() < idle));
    }

    /// Session `id`, the idle ones closed first.
    pub fn get(&self, id: i64, idle: Duration) -> Option<Arc<Mutex<Session>>> {
        self.sweep(idle);
        self.open.lock().unwrap_or_else(|p| p.into_inner()).get(&id).cloned()
    }

    /// Hold a new session: its id, and `view` of it.
    pub fn insert<T>(&self, session: Session, view: impl FnOnce(i64, &Session) -> T) -> (i64, T) {
        let id = self.next.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        let seen = view(id, &session);
        self.open.lock().unwrap_or_else(|p| p.into_inner()).insert(id, Arc::new(Mutex::new(session)));
        (id, seen)
    }

    pub fn remove(&self, id: i64) {
        self.open.lock().unwrap_or_else(|p| p.into_inner()).remove(&id);
    }

    /// Open sessions now.
    pub fn len(&self) -> usize {
        self.open.lock().unwrap_or_else(|p| p.into_inner()).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
