//! The SQLite store: scenarios with revisions, batches with their results.
//! One connection in WAL mode behind a mutex; handlers reach it on tokio's blocking pool.

use crate::error::{ApiError, ApiResult};
use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Migrations, applied in order; `PRAGMA user_version` records how many ran.
const MIGRATIONS: &[&str] = &[r#"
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
"#];

#[derive(Clone)]
pub struct Db {
    conn: Arc<Mutex<Connection>>,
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
        for (i, m) in MIGRATIONS.iter().enumerate().skip(version as usize) {
            conn.execute_batch(m).map_err(e)?;
            conn.pragma_update(None, "user_version", (i + 1) as i64).map_err(e)?;
        }
        // A batch that was running when the server stopped cannot resume: say so.
        conn.execute(
            "UPDATE batches SET status = 'interrupted', finished_at = ?1 WHERE status IN ('queued', 'running')",
            params![now()],
        )
        .map_err(e)?;
        Ok(Db { conn: Arc::new(Mutex::new(conn)) })
    }

    /// Run `f` with the connection on the blocking pool.
    pub async fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce(&mut Connection) -> ApiResult<T> + Send + 'static,
    ) -> ApiResult<T> {
        let conn = self.conn.clone();
        tokio::task::spawn_blocking(move || {
            let mut c = conn.lock().map_err(|_| ApiError::internal("database mutex poisoned"))?;
            f(&mut c)
        })
        .await
        .map_err(ApiError::internal)?
    }

    /// Synchronous access (batch workers, which already run off the async threads).
    pub fn with<T>(&self, f: impl FnOnce(&mut Connection) -> ApiResult<T>) -> ApiResult<T> {
        let mut c = self.conn.lock().map_err(|_| ApiError::internal("database mutex poisoned"))?;
        f(&mut c)
    }
}

/// A stored scenario's summary.
#[derive(Debug, Clone, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ScenarioSummary {
    pub id: i64,
    pub name: String,
    pub description: String,
    /// Latest revision number (1 at creation).
    pub revision: i64,
    pub created_at: String,
    pub updated_at: String,
}

/// One stored revision with its body.
#[derive(Debug, Clone, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Revision {
    pub id: i64,
    pub revision: i64,
    pub name: String,
    pub description: String,
    pub model_version: String,
    pub created_at: String,
    pub scenario: serde_json::Value,
}

/// Columns of [`summary_row`].
pub const SUMMARY_COLUMNS: &str = "id, name, description, latest_revision, created_at, updated_at";

/// A scenarios row (selected with [`SUMMARY_COLUMNS`]) as a summary.
pub fn summary_row(r: &rusqlite::Row) -> rusqlite::Result<ScenarioSummary> {
    Ok(ScenarioSummary {
        id: r.get(0)?,
        name: r.get(1)?,
        description: r.get(2)?,
        revision: r.get(3)?,
        created_at: r.get(4)?,
        updated_at: r.get(5)?,
    })
}

pub fn summary(c: &Connection, id: i64) -> ApiResult<Option<ScenarioSummary>> {
    Ok(c.query_row(&format!("SELECT {SUMMARY_COLUMNS} FROM scenarios WHERE id = ?1"), params![id], summary_row)
        .optional()?)
}

pub fn revision(c: &Connection, id: i64, rev: Option<i64>) -> ApiResult<Option<Revision>> {
    let row = match rev {
        Some(n) => c
            .query_row(
                "SELECT revision, name, description, body, model_version, created_at FROM revisions
                 WHERE scenario_id = ?1 AND revision = ?2",
                params![id, n],
                rev_row,
            )
            .optional()?,
        None => c
            .query_row(
                "SELECT revision, name, description, body, model_version, created_at FROM revisions
                 WHERE scenario_id = ?1 ORDER BY revision DESC LIMIT 1",
                params![id],
                rev_row,
            )
            .optional()?,
    };
    row.map(|(revision, name, description, body, model_version, created_at)| {
        Ok(Revision {
            id,
            revision,
            name,
            description,
            model_version,
            created_at,
            scenario: serde_json::from_str(&body).map_err(ApiError::internal)?,
        })
    })
    .transpose()
}

type RevRow = (i64, String, String, String, String, String);

fn rev_row(r: &rusqlite::Row) -> rusqlite::Result<RevRow> {
    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?))
}
