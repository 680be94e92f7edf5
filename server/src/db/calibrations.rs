//! Stored calibrations: the request, the last progress, the result or the error.

use super::{now, Status, StoreError};
use rusqlite::{params, Connection, OptionalExtension};

/// A calibration's row; `request`, `progress` and `result` are JSON text.
#[derive(Debug)]
pub struct CalibrationRow {
    pub status: Status,
    pub request: String,
    pub progress: String,
    pub result: Option<String>,
    pub error: Option<String>,
    pub model_version: String,
    pub created_at: String,
    pub finished_at: Option<String>,
}

/// Store a queued calibration; its id and creation time.
pub fn insert(c: &Connection, request: &str, progress: &str) -> Result<(i64, String), StoreError> {
    let t = now();
    c.execute(
        "INSERT INTO calibrations (status, request, progress, model_version, created_at) VALUES ('queued', ?1, ?2, ?3, ?4)",
        params![request, progress, ridelab_core::MODEL_VERSION, t],
    )?;
    Ok((c.last_insert_rowid(), t))
}

pub fn set_running(c: &Connection, id: i64) -> Result<(), StoreError> {
    c.execute("UPDATE calibrations SET status = 'running' WHERE id = ?1", params![id])?;
    Ok(())
}

pub fn set_progress(c: &Connection, id: i64, progress: &str) -> Result<(), StoreError> {
    c.prepare_cached("UPDATE calibrations SET progress = ?1 WHERE id = ?2")?.execute(params![progress, id])?;
    Ok(())
}

/// Record how a calibration ended.
pub fn finish(
    c: &Connection,
    id: i64,
    status: Status,
    result: Option<&str>,
    error: Option<&str>,
) -> Result<(), StoreError> {
    c.execute(
        "UPDATE calibrations SET status = ?1, result = ?2, error = ?3, finished_at = ?4 WHERE id = ?5",
        params![status.name(), result, error, now(), id],
    )?;
    Ok(())
}

/// A calibration's row (None: no such calibration).
pub fn load(c: &Connection, id: i64) -> Result<Option<CalibrationRow>, StoreError> {
    let row = c
        .prepare_cached(
            "SELECT status, request, progress, result, error, model_version, created_at, finished_at
             FROM calibrations WHERE id = ?1",
        )?
        .query_row(params![id], |r| {
            Ok(CalibrationRow {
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

/// Delete a calibration; false if there was none.
pub fn delete(c: &Connection, id: i64) -> Result<bool, StoreError> {
    Ok(c.execute("DELETE FROM calibrations WHERE id = ?1", params![id])? > 0)
}
