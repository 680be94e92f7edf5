//! Stored searches, calibrations and tunings alike (one table, told apart by `kind`): the
//! request, the last progress, the result or the error.

use super::{now, Status, StoreError};
use rusqlite::{params, Connection, OptionalExtension};

/// What a search fits or optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Physics parameters fitted to measured runs (`/api/calibrations`).
    Calibration,
    /// Controller gains optimised over a scenario set (`/api/tunings`).
    Tuning,
}

impl Kind {
    /// The stored `kind` and the noun in messages.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Calibration => "calibration",
            Kind::Tuning => "tuning",
        }
    }
    /// The collection's path (`/api/calibrations`).
    pub fn collection(self) -> &'static str {
        match self {
            Kind::Calibration => "/api/calibrations",
            Kind::Tuning => "/api/tunings",
        }
    }
}

/// A search's row; `request`, `progress` and `result` are JSON text.
#[derive(Debug)]
pub struct SearchRow {
    pub status: Status,
    pub request: String,
    pub progress: String,
    pub result: Option<String>,
    pub error: Option<String>,
    pub model_version: String,
    pub created_at: String,
    pub finished_at: Option<String>,
}

/// Store a queued search; its id and creation time.
pub fn insert(
    c: &mut Connection,
    client: &super::Writer,
    kind: Kind,
    request: &str,
    progress: &str,
) -> Result<(i64, String), StoreError> {
    let tx = c.transaction()?;
    super::quota::check(&tx, &client.id, (request.len() + progress.len()) as i64, client.quota)?;
    let t = now();
    tx.execute(
        "INSERT INTO searches (kind, status, request, progress, model_version, created_at, client) VALUES (?1, 'queued', ?2, ?3, ?4, ?5, ?6)",
        params![kind.name(), request, progress, ridelab_model::MODEL_VERSION, t, client.id],
    )?;
    let id = tx.last_insert_rowid();
    tx.commit()?;
    Ok((id, t))
}

pub fn set_running(c: &Connection, id: i64) -> Result<(), StoreError> {
    c.execute("UPDATE searches SET status = 'running' WHERE id = ?1", params![id])?;
    Ok(())
}

pub fn set_progress(c: &Connection, id: i64, progress: &str) -> Result<(), StoreError> {
    c.prepare_cached("UPDATE searches SET progress = ?1 WHERE id = ?2")?.execute(params![progress, id])?;
    Ok(())
}

/// Record how a search ended.
pub fn finish(
    c: &Connection,
    id: i64,
    status: Status,
    result: Option<&str>,
    error: Option<&str>,
) -> Result<(), StoreError> {
    c.execute(
        "UPDATE searches SET status = ?1, result = ?2, error = ?3, finished_at = ?4 WHERE id = ?5",
        params![status.name(), result, error, now(), id],
    )?;
    Ok(())
}

/// A search's row (None: no search of this kind has this id).
pub fn load(c: &Connection, kind: Kind, id: i64) -> Result<Option<SearchRow>, StoreError> {
    let row = c
        .prepare_cached(
            "SELECT status, request, progress, result, error, model_version, created_at, finished_at
             FROM searches WHERE id = ?1 AND kind = ?2",
        )?
        .query_row(params![id, kind.name()], |r| {
            Ok(SearchRow {
                status: Status::parse(&r.get::<_, String>(0)?),
                request: r.get(1)?,
                progress: r.get(2)?,
                result: r.get(3)?,
                error: r.get(4)?,
                model_version: r.get(5)?,
                created_at: r.get(6)?,
                finished_at: r.get(7)?,
            })
        })
        .optional()?;
    Ok(row)
}

/// Up to `limit` searches of `kind` with ids above `after`, by id: (id, status, progress,
/// created_at, finished_at, model_version).
pub fn list(c: &Connection, kind: Kind, after: i64, limit: i64) -> Result<Vec<(i64, SearchRow)>, StoreError> {
    let mut stmt = c.prepare_cached(
        "SELECT id, status, progress, model_version, created_at, finished_at FROM searches
         WHERE kind = ?1 AND id > ?2 ORDER BY id LIMIT ?3",
    )?;
    let rows = stmt
        .query_map(params![kind.name(), after, limit], |r| {
            Ok((
                r.get(0)?,
                SearchRow {
                    status: Status::parse(&r.get::<_, String>(1)?),
                    request: String::new(),
                    progress: r.get(2)?,
                    result: None,
                    error: None,
                    model_version: r.get(3)?,
                    created_at: r.get(4)?,
                    finished_at: r.get(5)?,
                },
            ))
        })?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// Delete a search; false if there was none of this kind.
pub fn delete(c: &Connection, kind: Kind, id: i64) -> Result<bool, StoreError> {
    Ok(c.execute("DELETE FROM searches WHERE id = ?1 AND kind = ?2", params![id, kind.name()])? > 0)
}
