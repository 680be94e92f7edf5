//! What each client has stored, and the quota a write is checked against in the same
//! transaction: one client cannot fill the disk for every other.

use super::StoreError;
use rusqlite::{params, Connection};

/// Bytes one run's result row of a batch takes at most, about (its overrides and its metrics
/// as JSON): what a batch books for each of its runs when it is accepted.
pub const ROW_BYTES: i64 = 1024;

/// What `client` has stored, bytes: its scenarios' revisions, its batches' requests and result
/// rows (booked at acceptance), its calibrations' and tunings' requests and results.
pub fn stored_by(c: &Connection, client: &str) -> Result<i64, StoreError> {
    let revisions: i64 = c
        .prepare_cached(
            "SELECT COALESCE(SUM(LENGTH(body) + LENGTH(name) + LENGTH(description)), 0) FROM revisions WHERE client = ?1",
        )?
        .query_row(params![client], |r| r.get(0))?;
    let batches: i64 = c
        .prepare_cached("SELECT COALESCE(SUM(LENGTH(request) + total * ?2), 0) FROM batches WHERE client = ?1")?
        .query_row(params![client, ROW_BYTES], |r| r.get(0))?;
    let searches: i64 = c
        .prepare_cached(
            "SELECT COALESCE(SUM(LENGTH(request) + LENGTH(progress) + COALESCE(LENGTH(result), 0)), 0) FROM searches WHERE client = ?1",
        )?
        .query_row(params![client], |r| r.get(0))?;
    Ok(revisions + batches + searches)
}

/// Refuse `bytes` more for `client` when it would pass `limit` (`StoreError::Quota`).
pub fn check(c: &Connection, client: &str, bytes: i64, limit: u64) -> Result<(), StoreError> {
    let stored = stored_by(c, client)?;
    if stored.saturating_add(bytes) as u64 > limit {
        return Err(StoreError::Quota { stored: stored as u64, limit });
    }
    Ok(())
}
