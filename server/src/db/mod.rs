//! The SQLite store: scenarios with revisions, batches with their results, searches
//! (calibrations and tunings).
//! One connection in WAL mode, owned by one thread: handlers and batch workers send it jobs
//! and wait for the answers, in arrival order (no lock, no pool of threads contending).
//!
//! Every SQL statement lives here, behind a named function per resource ([`scenarios`],
//! [`batches`], [`searches`]) taking the connection and returning [`StoreError`]; the
//! routes and the job runners only call them (through [`Db::call`], [`Db::with`] or
//! [`Db::submit`]) and turn a `StoreError` into the API's error at the edge.

pub mod batches;
pub mod idempotency;
pub mod links;
pub mod quota;
pub mod scenarios;
pub mod searches;

pub use scenarios::{Revision, RevisionInfo, ScenarioSummary};

use rusqlite::{params, Connection};
use serde::Serialize;
use std::path::Path;
use std::sync::mpsc;

/// Migrations, applied in order; `PRAGMA user_version` records how many ran.
const MIGRATIONS: &[&str] = &[
    r#"
CREATE TABLE scenarios (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    name TEXT NOT NULL,
    description TEXT NOT NULL DEFAULT '',
    latest_revision INTEGER NOT NULL,
    created_at TEXT NOT NULL,
    updated_at TEXT NOT NULL
);
CREATE INDEX scenarios_name ON scenarios(name);
CREATE TABLE revisions (
    scenario_id INTEGER NOT NULL REFERENCES scenarios(id) ON DELETE CASCADE,
    revision INTEGER NOT NULL,
    name TEXT NOT NULL,
    description TEXT NOT NULL,
    body TEXT NOT NULL,
    model_version TEXT NOT NULL,
    created_at TEXT NOT NULL,
    PRIMARY KEY (scenario_id, revision)
);
CREATE TABLE batches (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    status TEXT NOT NULL,
    total INTEGER NOT NULL,
    done INTEGER NOT NULL DEFAULT 0,
    request TEXT NOT NULL,
    columns TEXT NOT NULL,
    model_version TEXT NOT NULL,
    created_at TEXT NOT NULL,
    finished_at TEXT
);
CREATE TABLE batch_results (
    batch_id INTEGER NOT NULL REFERENCES batches(id) ON DELETE CASCADE,
    variant INTEGER NOT NULL,
    mode TEXT NOT NULL,
    overrides TEXT NOT NULL,
    metrics TEXT,
    error TEXT,
    PRIMARY KEY (batch_id, variant, mode)
);
"#,
    r#"
CREATE TABLE calibrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    status TEXT NOT NULL,
    request TEXT NOT NULL,
    progress TEXT NOT NULL,
    result TEXT,
    error TEXT,
    model_version TEXT NOT NULL,
    created_at TEXT NOT NULL,
    finished_at TEXT
);
"#,
    // Tunings are stored as calibrations are: one table of searches, told apart by kind.
    r#"
ALTER TABLE calibrations RENAME TO searches;
ALTER TABLE searches ADD COLUMN kind TEXT NOT NULL DEFAULT 'calibration';
"#,
    // Who wrote each row (the client's IP address; '' before this), for the per-client quota.
    r#"
ALTER TABLE revisions ADD COLUMN client TEXT NOT NULL DEFAULT '';
ALTER TABLE batches ADD COLUMN client TEXT NOT NULL DEFAULT '';
ALTER TABLE searches ADD COLUMN client TEXT NOT NULL DEFAULT '';
-- What each client stores, bytes (LENGTH of a BLOB: bytes, not characters), kept by triggers as rows come and go (db::quota; a batch
-- books 1024 bytes a run, quota::ROW_BYTES).
CREATE TABLE client_usage (client TEXT PRIMARY KEY, bytes INTEGER NOT NULL);
INSERT INTO client_usage (client, bytes) SELECT '',
    (SELECT COALESCE(SUM(LENGTH(CAST(body AS BLOB)) + LENGTH(CAST(name AS BLOB)) + LENGTH(CAST(description AS BLOB))), 0) FROM revisions)
  + (SELECT COALESCE(SUM(LENGTH(CAST(request AS BLOB)) + total * 1024), 0) FROM batches)
  + (SELECT COALESCE(SUM(LENGTH(CAST(request AS BLOB)) + LENGTH(CAST(progress AS BLOB)) + COALESCE(LENGTH(CAST(result AS BLOB)), 0)), 0) FROM searches);
CREATE TRIGGER revisions_stored AFTER INSERT ON revisions BEGIN
  INSERT INTO client_usage (client, bytes) VALUES (NEW.client, LENGTH(CAST(NEW.body AS BLOB)) + LENGTH(CAST(NEW.name AS BLOB)) + LENGTH(CAST(NEW.description AS BLOB)))
    ON CONFLICT(client) DO UPDATE SET bytes = bytes + excluded.bytes;
END;
CREATE TRIGGER revisions_freed AFTER DELETE ON revisions BEGIN
  UPDATE client_usage SET bytes = bytes - (LENGTH(CAST(OLD.body AS BLOB)) + LENGTH(CAST(OLD.name AS BLOB)) + LENGTH(CAST(OLD.description AS BLOB))) WHERE client = OLD.client;
END;
CREATE TRIGGER batches_stored AFTER INSERT ON batches BEGIN
  INSERT INTO client_usage (client, bytes) VALUES (NEW.client, LENGTH(CAST(NEW.request AS BLOB)) + NEW.total * 1024)
    ON CONFLICT(client) DO UPDATE SET bytes = bytes + excluded.bytes;
END;
CREATE TRIGGER batches_freed AFTER DELETE ON batches BEGIN
  UPDATE client_usage SET bytes = bytes - (LENGTH(CAST(OLD.request AS BLOB)) + OLD.total * 1024) WHERE client = OLD.client;
END;
CREATE TRIGGER searches_stored AFTER INSERT ON searches BEGIN
  INSERT INTO client_usage (client, bytes) VALUES (NEW.client, LENGTH(CAST(NEW.request AS BLOB)) + LENGTH(CAST(NEW.progress AS BLOB)) + COALESCE(LENGTH(CAST(NEW.result AS BLOB)), 0))
    ON CONFLICT(client) DO UPDATE SET bytes = bytes + excluded.bytes;
END;
CREATE TRIGGER searches_changed AFTER UPDATE ON searches BEGIN
  UPDATE client_usage SET bytes = bytes
    - (LENGTH(CAST(OLD.request AS BLOB)) + LENGTH(CAST(OLD.progress AS BLOB)) + COALESCE(LENGTH(CAST(OLD.result AS BLOB)), 0))
    + (LENGTH(CAST(NEW.request AS BLOB)) + LENGTH(CAST(NEW.progress AS BLOB)) + COALESCE(LENGTH(CAST(NEW.result AS BLOB)), 0)) WHERE client = NEW.client;
END;
CREATE TRIGGER searches_freed AFTER DELETE ON searches BEGIN
  UPDATE client_usage SET bytes = bytes - (LENGTH(CAST(OLD.request AS BLOB)) + LENGTH(CAST(OLD.progress AS BLOB)) + COALESCE(LENGTH(CAST(OLD.result AS BLOB)), 0)) WHERE client = OLD.client;
END;
"#,
    // Short share links (db::links), counted in their client's quota.
    r#"
CREATE TABLE links (
    code TEXT PRIMARY KEY,
    body TEXT NOT NULL,
    client TEXT NOT NULL DEFAULT '',
    created_at TEXT NOT NULL
);
CREATE TRIGGER links_stored AFTER INSERT ON links BEGIN
  INSERT INTO client_usage (client, bytes) VALUES (NEW.client, LENGTH(CAST(NEW.body AS BLOB)) + LENGTH(CAST(NEW.code AS BLOB)))
    ON CONFLICT(client) DO UPDATE SET bytes = bytes + excluded.bytes;
END;
CREATE TRIGGER links_freed AFTER DELETE ON links BEGIN
  UPDATE client_usage SET bytes = bytes - (LENGTH(CAST(OLD.body AS BLOB)) + LENGTH(CAST(OLD.code AS BLOB))) WHERE client = OLD.client;
END;
"#,
    // Idempotency keys of job creations (db::idempotency): the first answer, replayed.
    r#"
CREATE TABLE idempotency (
    client TEXT NOT NULL,
    key TEXT NOT NULL,
    path TEXT NOT NULL,
    body_hash TEXT NOT NULL,
    status INTEGER NOT NULL,
    location TEXT,
    response TEXT NOT NULL,
    created_at TEXT NOT NULL,
    PRIMARY KEY (client, key, path)
);
"#,
];

/// A 64-bit FNV-1a hash: stable across builds and platforms (stored hashes stay comparable).
pub fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A unit of work for the database thread.
type Job = Box<dyn FnOnce(&mut Connection) + Send>;

/// A handle on the database thread; clones share it. The thread ends (closing the connection)
/// when the last handle is dropped.
#[derive(Clone)]
pub struct Db {
    jobs: mpsc::Sender<Job>,
}

pub fn now() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true)
}

impl Db {
    /// Open (creating and migrating if needed) the database file.
    pub fn open(path: &Path) -> Result<Db, String> {
        let conn = Connection::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::setup(conn)
    }

    /// A private in-memory database (tests).
    pub fn memory() -> Result<Db, String> {
        Self::setup(Connection::open_in_memory().map_err(|e| e.to_string())?)
    }

    fn setup(conn: Connection) -> Result<Db, String> {
        let e = |e: rusqlite::Error| e.to_string();
        conn.pragma_update(None, "journal_mode", "WAL").map_err(e)?;
        conn.pragma_update(None, "foreign_keys", "ON").map_err(e)?;
        conn.pragma_update(None, "synchronous", "NORMAL").map_err(e)?;
        conn.busy_timeout(std::time::Duration::from_secs(5)).map_err(e)?;
        let version: i64 = conn.pragma_query_value(None, "user_version", |r| r.get(0)).map_err(e)?;
        // Each migration and its version number in one transaction: a stop half-way leaves the
        // database as it was. (A database migrated past a version is not for older binaries.)
        for (i, m) in MIGRATIONS.iter().enumerate().skip(version as usize) {
            conn.execute_batch(&format!("BEGIN;\n{m}\nPRAGMA user_version = {};\nCOMMIT;", i + 1)).map_err(e)?;
        }
        // A batch that was running when the server stopped cannot resume: say so, with `done`
        // true to the rows it stored.
        conn.execute(
            "UPDATE batches SET status = 'interrupted', finished_at = ?1,
                 done = (SELECT COUNT(*) FROM batch_results WHERE batch_id = batches.id)
             WHERE status IN ('queued', 'running')",
            params![now()],
        )
        .map_err(e)?;
        conn.execute(
            "UPDATE searches SET status = 'interrupted', finished_at = ?1 WHERE status IN ('queued', 'running')",
            params![now()],
        )
        .map_err(e)?;
        let (jobs, queue) = mpsc::channel::<Job>();
        std::thread::Builder::new()
            .name("ridelab-db".into())
            .spawn(move || {
                let mut conn = conn;
                for job in queue {
                    // A panicking job drops its reply channel (its caller gets an internal
                    // error); the thread and the connection carry on.
                    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(&mut conn)));
                }
            })
            .map_err(|e| format!("database thread: {e}"))?;
        Ok(Db { jobs })
    }

    fn send(&self, job: Job) -> Result<(), StoreError> {
        self.jobs.send(job).map_err(|_| StoreError::Stopped)
    }

    /// Run `f` on the database thread and await its answer. `f`'s error type is the caller's
    /// (a route's `ApiError`, say), as long as a store failure converts into it.
    pub async fn call<T: Send + 'static, E: From<StoreError> + Send + 'static>(
        &self,
        f: impl FnOnce(&mut Connection) -> Result<T, E> + Send + 'static,
    ) -> Result<T, E> {
        let (reply, answer) = tokio::sync::oneshot::channel();
        self.send(Box::new(move |c| {
            let _ = reply.send(f(c));
        }))?;
        answer.await.map_err(|_| StoreError::NoAnswer)?
    }

    /// Queue `f` on the database thread without waiting (it runs after every job sent before).
    pub fn submit(&self, f: impl FnOnce(&mut Connection) + Send + 'static) {
        if self.send(Box::new(f)).is_err() {
            tracing::error!("the database thread has stopped: a queued write was dropped");
        }
    }

    /// Run `f` on the database thread and block until it answers (batch workers, which run
    /// off the async threads).
    pub fn with<T: Send + 'static, E: From<StoreError> + Send + 'static>(
        &self,
        f: impl FnOnce(&mut Connection) -> Result<T, E> + Send + 'static,
    ) -> Result<T, E> {
        let (reply, answer) = mpsc::sync_channel(1);
        self.send(Box::new(move |c| {
            let _ = reply.send(f(c));
        }))?;
        answer.recv().map_err(|_| StoreError::NoAnswer)?
    }
}

/// What the store can fail with; the API turns it into a 500 that is logged, not described.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("the database thread has stopped")]
    Stopped,
    #[error("a database job failed without an answer")]
    NoAnswer,
    #[error("a stored row is corrupt: {0}")]
    Corrupt(String),
    /// The client's quota would be passed.
    #[error("this client has stored {stored} bytes; this write would pass its quota of {limit} bytes (--max-stored-mib-per-client): delete what it no longer needs")]
    Quota { stored: u64, limit: u64 },
}

/// Who writes a row, and the quota the write is checked against: the client's key (its IP
/// address, '' for requests that came over no connection) and its limit, bytes.
#[derive(Clone, Debug)]
pub struct Writer {
    pub id: String,
    pub quota: u64,
}

/// Where a batch (or a calibration) is in its life; stored as its snake_case name.
#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Queued,
    Running,
    Done,
    Cancelled,
    /// Cut off by a stop of the server.
    Interrupted,
    Failed,
}

impl Status {
    pub const fn name(self) -> &'static str {
        match self {
            Status::Queued => "queued",
            Status::Running => "running",
            Status::Done => "done",
            Status::Cancelled => "cancelled",
            Status::Interrupted => "interrupted",
            Status::Failed => "failed",
        }
    }

    /// The stored name back (an unknown one reads as failed).
    pub fn parse(s: &str) -> Status {
        [Status::Queued, Status::Running, Status::Done, Status::Cancelled, Status::Interrupted, Status::Failed]
            .into_iter()
            .find(|st| st.name() == s)
            .unwrap_or(Status::Failed)
    }

    pub const fn finished(self) -> bool {
        !matches!(self, Status::Queued | Status::Running)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_storage_quota_s_kept_figure_is_the_rows_sum_as_rows_come_and_go() {
        let db = crate::db::Db::memory().unwrap();
        db.with(|c| {
            let w = crate::db::Writer { id: "10.0.0.1".into(), quota: u64::MAX };
            let s = crate::db::scenarios::insert(c, &w, "one", "", "{}")?;
            crate::db::scenarios::update(c, &w, s.id, 1, None, Some("longer".into()), "{\"a\": 1}")?;
            let b = crate::db::batches::insert(c, &w, 12, "{\"request\": true}", "[]")?;
            let (q, _) = crate::db::searches::insert(c, &w, crate::db::searches::Kind::Tuning, "{}", "{\"p\": 0}")?;
            crate::db::searches::finish(c, q, crate::db::Status::Done, Some("{\"front\": []}"), None)?;
            assert_eq!(quota::stored_by(c, &w.id)?, quota::summed(c, &w.id)?);
            assert!(quota::stored_by(c, &w.id)? >= 12 * quota::ROW_BYTES);
            crate::db::scenarios::delete(c, s.id)?;
            crate::db::batches::delete(c, b)?;
            let revisions: i64 = c.query_row("SELECT COUNT(*) FROM revisions", [], |r| r.get(0))?;
            assert_eq!(revisions, 0, "the scenario's revisions went with it");
            assert_eq!(quota::stored_by(c, &w.id)?, quota::summed(c, &w.id)?);
            assert!(quota::stored_by(c, &w.id)? < quota::ROW_BYTES, "the batch's booking given back");
            assert_eq!(quota::stored_by(c, "10.0.0.2")?, 0);
            Ok::<_, StoreError>(())
        })
        .unwrap();
    }
}
