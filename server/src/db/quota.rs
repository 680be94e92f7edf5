//! What each client has stored, and the quota a write is checked against in the same
//! transaction: one client cannot fill the disk for every other.

use super::StoreError;
use rusqlite::{params, Connection, OptionalExtension};

/// Bytes one run's result row of a batch takes at most, about (its overrides and its metrics
/// as JSON): what a batch books for each of its runs when it is accepted (the store's triggers
/// book the same; a test holds them together).
pub const ROW_BYTES: i64 = 1024;

/// What `client` has stored, bytes: its scenarios' revisions, its batches' requests and result
/// rows (booked at acceptance), its calibrations' and tunings' requests, progress and results,
/// its share links.
/// Kept as rows come and go by the store's triggers (migration 4), so a check costs one lookup.
pub fn stored_by(c: &Connection, client: &str) -> Result<i64, StoreError> {
    Ok(c.prepare_cached("SELECT bytes FROM client_usage WHERE client = ?1")?
        .query_row(params![client], |r| r.get(0))
        .optional()?
        .unwrap_or(0))
}

/// The same figure summed from the rows themselves (what the triggers keep), for the tests.
pub fn summed(c: &Connection, client: &str) -> Result<i64, StoreError> {
    let one =
        |sql: &str| -> Result<i64, StoreError> { Ok(c.query_row(sql, params![client, ROW_BYTES], |r| r.get(0))?) };
    Ok(one("SELECT COALESCE(SUM(LENGTH(CAST(body AS BLOB)) + LENGTH(CAST(name AS BLOB)) + LENGTH(CAST(description AS BLOB))), 0) + 0 * ?2 FROM revisions WHERE client = ?1")?
        + one("SELECT COALESCE(SUM(LENGTH(CAST(request AS BLOB)) + total * ?2), 0) FROM batches WHERE client = ?1")?
        + one("SELECT COALESCE(SUM(LENGTH(CAST(request AS BLOB)) + LENGTH(CAST(progress AS BLOB)) + COALESCE(LENGTH(CAST(result AS BLOB)), 0)), 0) + 0 * ?2 FROM searches WHERE client = ?1")?
        + one("SELECT COALESCE(SUM(LENGTH(CAST(body AS BLOB)) + LENGTH(CAST(code AS BLOB))), 0) + 0 * ?2 FROM links WHERE client = ?1")?)
}

/// Refuse `bytes` more for `client` when it would pass `limit` (`StoreError::Quota`).
pub fn check(c: &Connection, client: &str, bytes: i64, limit: u64) -> Result<(), StoreError> {
    let stored = stored_by(c, client)?;
    if stored.saturating_add(bytes) as u64 > limit {
        return Err(StoreError::Quota { stored: stored as u64, limit });
    }
    Ok(())
}
