//! Idempotency keys of job creations: the first answer to a (client, key, path), replayed to
//! a retry with the same body; a day's worth kept.

use super::{now, StoreError};
use rusqlite::{params, Connection, OptionalExtension};

/// The first answer to a key.
#[derive(Debug, Clone, PartialEq)]
pub struct Stored {
    /// The body's hash ([`super::fnv1a`], hex): a retry must send the same body.
    pub body_hash: String,
    pub status: u16,
    pub location: Option<String>,
    pub response: String,
}

/// How long a key is remembered, s.
pub const KEPT_S: i64 = 24 * 3600;

pub fn find(c: &Connection, client: &str, key: &str, path: &str) -> Result<Option<Stored>, StoreError> {
    Ok(c.prepare_cached(
        "SELECT body_hash, status, location, response FROM idempotency WHERE client = ?1 AND key = ?2 AND path = ?3
         AND created_at >= strftime('%Y-%m-%dT%H:%M:%fZ', 'now', ?4)",
    )?
    .query_row(params![client, key, path, format!("-{KEPT_S} seconds")], |r| {
        Ok(Stored {
            body_hash: r.get(0)?,
            status: r.get::<_, i64>(1)? as u16,
            location: r.get(2)?,
            response: r.get(3)?,
        })
    })
    .optional()?)
}

/// Remember the answer to a key (forgetting keys older than [`KEPT_S`]).
pub fn store(c: &Connection, client: &str, key: &str, path: &str, answer: &Stored) -> Result<(), StoreError> {
    c.execute(
        "DELETE FROM idempotency WHERE created_at < strftime('%Y-%m-%dT%H:%M:%fZ', 'now', ?1)",
        params![format!("-{KEPT_S} seconds")],
    )?;
    c.execute(
        "INSERT OR REPLACE INTO idempotency (client, key, path, body_hash, status, location, response, created_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
        params![client, key, path, answer.body_hash, answer.status as i64, answer.location, answer.response, now()],
    )?;
    Ok(())
}
