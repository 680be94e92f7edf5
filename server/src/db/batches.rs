//! Stored batches and their result rows (one per variant and mode).

use super::{now, Status, StoreError};
use rusqlite::{params, Connection, OptionalExtension};

/// A batch's row.
#[derive(Debug)]
pub struct BatchRow {
    pub status: Status,
    /// Variant × mode runs in the batch, and how many were stored when it last updated.
    pub total: usize,
    pub done: usize,
    /// The request as stored: `{columns, modes, base}` (JSON text).
    pub request: String,
    /// The overridden paths, the CSV's columns (JSON text).
    pub columns: String,
    pub created_at: String,
    pub finished_at: Option<String>,
    pub model_version: String,
}

/// One stored result: variant index, mode name, overrides, metrics and error (JSON text).
pub type ResultRow = (i64, String, String, Option<String>, Option<String>);

/// Store a queued batch; its id.
pub fn insert(
    c: &mut Connection,
    client: &super::Writer,
    total: usize,
    request: &str,
    columns: &str,
) -> Result<i64, StoreError> {
    let tx = c.transaction()?;
    let booked = (request.len() as i64).saturating_add((total as i64).saturating_mul(super::quota::ROW_BYTES));
    super::quota::check(&tx, &client.id, booked, client.quota)?;
    tx.execute(
        "INSERT INTO batches (status, total, request, columns, model_version, created_at, client) VALUES ('queued', ?1, ?2, ?3, ?4, ?5, ?6)",
        params![total as i64, request, columns, ridelab_model::MODEL_VERSION, now(), client.id],
    )?;
    let id = tx.last_insert_rowid();
    tx.commit()?;
    Ok(id)
}

pub fn set_running(c: &Connection, id: i64) -> Result<(), StoreError> {
    c.execute("UPDATE batches SET status = 'running' WHERE id = ?1", params![id])?;
    Ok(())
}

/// Store one run's result.
pub fn insert_result(
    c: &Connection,
    id: i64,
    variant: i64,
    mode: &str,
    overrides: &str,
    metrics: Option<&str>,
    error: Option<&str>,
) -> Result<(), StoreError> {
    c.prepare_cached(
        "INSERT INTO batch_results (batch_id, variant, mode, overrides, metrics, error) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
    )?
    .execute(params![id, variant, mode, overrides, metrics, error])?;
    Ok(())
}

/// Record how a batch ended (`done`: the runs stored).
pub fn finish(c: &Connection, id: i64, status: Status, done: usize) -> Result<(), StoreError> {
    c.execute(
        "UPDATE batches SET status = ?2, done = ?3, finished_at = ?4 WHERE id = ?1",
        params![id, status.name(), done as i64, now()],
    )?;
    Ok(())
}

/// A batch's row (None: no such batch).
pub fn load(c: &Connection, id: i64) -> Result<Option<BatchRow>, StoreError> {
    let row = c
        .prepare_cached(
            "SELECT status, total, done, request, columns, created_at, finished_at, model_version FROM batches WHERE id = ?1",
        )?
        .query_row(params![id], |r| {
            Ok(BatchRow {
                status: Status::parse(&r.get::<_, String>(0)?),
                total: r.get::<_, i64>(1)?.max(0) as usize,
                done: r.get::<_, i64>(2)?.max(0) as usize,
                request: r.get(3)?,
                columns: r.get(4)?,
                created_at: r.get(5)?,
                finished_at: r.get(6)?,
                model_version: r.get(7)?,
            })
        })
        .optional()?;
    Ok(row)
}

/// Up to `limit` batches with ids above `after`, by id (their request and columns left empty).
pub fn list(c: &Connection, after: i64, limit: i64) -> Result<Vec<(i64, BatchRow)>, StoreError> {
    let mut stmt = c.prepare_cached(
        "SELECT id, status, total, done, created_at, finished_at, model_version FROM batches WHERE id > ?1 ORDER BY id LIMIT ?2",
    )?;
    let rows = stmt
        .query_map(params![after, limit], |r| {
            Ok((
                r.get(0)?,
                BatchRow {
                    status: Status::parse(&r.get::<_, String>(1)?),
                    total: r.get::<_, i64>(2)?.max(0) as usize,
                    done: r.get::<_, i64>(3)?.max(0) as usize,
                    request: String::new(),
                    columns: String::new(),
                    created_at: r.get(4)?,
                    finished_at: r.get(5)?,
                    model_version: r.get(6)?,
                },
            ))
        })?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// A batch's stored results, by variant then mode.
pub fn results(c: &Connection, id: i64) -> Result<Vec<ResultRow>, StoreError> {
    let mut stmt = c.prepare_cached(
        "SELECT variant, mode, overrides, metrics, error FROM batch_results WHERE batch_id = ?1 ORDER BY variant, mode",
    )?;
    let rows = stmt
        .query_map(params![id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)))?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// Delete a batch with its results; false if there was none.
pub fn delete(c: &Connection, id: i64) -> Result<bool, StoreError> {
    Ok(c.execute("DELETE FROM batches WHERE id = ?1", params![id])? > 0)
}
