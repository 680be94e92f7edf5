//! Stored scenarios and their revisions: every revision is kept, the scenario row points at
//! the latest.

use super::{now, StoreError};
use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;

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
    /// The resolved scenario, passed through as stored (JSON text validated at write).
    #[schemars(with = "ridelab_model::Scenario")]
    pub scenario: Box<serde_json::value::RawValue>,
}

/// Columns of [`summary_row`].
const SUMMARY_COLUMNS: &str = "id, name, description, latest_revision, created_at, updated_at";

/// A scenarios row (selected with [`SUMMARY_COLUMNS`]) as a summary.
fn summary_row(r: &rusqlite::Row) -> rusqlite::Result<ScenarioSummary> {
    Ok(ScenarioSummary {
        id: r.get(0)?,
        name: r.get(1)?,
        description: r.get(2)?,
        revision: r.get(3)?,
        created_at: r.get(4)?,
        updated_at: r.get(5)?,
    })
}

/// The scenario's summary (None: no such scenario).
pub fn summary(c: &Connection, id: i64) -> Result<Option<ScenarioSummary>, StoreError> {
    Ok(c.prepare_cached(&format!("SELECT {SUMMARY_COLUMNS} FROM scenarios WHERE id = ?1"))?
        .query_row(params![id], summary_row)
        .optional()?)
}

/// Revision `rev` of a scenario, or its latest (None: no such scenario or revision).
pub fn revision(c: &Connection, id: i64, rev: Option<i64>) -> Result<Option<Revision>, StoreError> {
    let row = match rev {
        // Prepared once per connection (rusqlite's statement cache).
        Some(n) => c
            .prepare_cached(
                "SELECT revision, name, description, body, model_version, created_at FROM revisions
                 WHERE scenario_id = ?1 AND revision = ?2",
            )?
            .query_row(params![id, n], rev_row)
            .optional()?,
        None => c
            .prepare_cached(
                "SELECT revision, name, description, body, model_version, created_at FROM revisions
                 WHERE scenario_id = ?1 ORDER BY revision DESC LIMIT 1",
            )?
            .query_row(params![id], rev_row)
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
            scenario: serde_json::value::RawValue::from_string(body).map_err(|e| StoreError::Corrupt(e.to_string()))?,
        })
    })
    .transpose()
}

type RevRow = (i64, String, String, String, String, String);

fn rev_row(r: &rusqlite::Row) -> rusqlite::Result<RevRow> {
    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?))
}

/// One revision's facts, without its body.
#[derive(Debug, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct RevisionInfo {
    pub revision: i64,
    pub name: String,
    pub description: String,
    pub model_version: String,
    pub created_at: String,
}

/// Store a new scenario as its revision 1 (`body`: the resolved scenario's JSON text).
pub fn insert(
    c: &mut Connection,
    client: &super::Writer,
    name: &str,
    description: &str,
    body: &str,
) -> Result<ScenarioSummary, StoreError> {
    let tx = c.transaction()?;
    super::quota::check(&tx, &client.id, (name.len() + description.len() + body.len()) as i64, client.quota)?;
    let t = now();
    tx.execute(
        "INSERT INTO scenarios (name, description, latest_revision, created_at, updated_at) VALUES (?1, ?2, 1, ?3, ?3)",
        params![name, description, t],
    )?;
    let id = tx.last_insert_rowid();
    tx.execute(
        "INSERT INTO revisions (scenario_id, revision, name, description, body, model_version, created_at, client)
         VALUES (?1, 1, ?2, ?3, ?4, ?5, ?6, ?7)",
        params![id, name, description, body, ridelab_model::MODEL_VERSION, t, client.id],
    )?;
    let summary = summary(&tx, id)?.ok_or_else(|| StoreError::Corrupt(format!("scenario {id} vanished")))?;
    tx.commit()?;
    Ok(summary)
}

/// One page of scenarios whose name contains `name` (literally), by id, and how many match.
pub fn list(c: &Connection, name: &str, limit: i64, offset: i64) -> Result<(Vec<ScenarioSummary>, i64), StoreError> {
    // LIKE's own characters match literally: the escape character first.
    let pattern = format!("%{}%", name.replace('\\', "\\\\").replace('%', "\\%").replace('_', "\\_"));
    let total: i64 =
        c.query_row("SELECT COUNT(*) FROM scenarios WHERE name LIKE ?1 ESCAPE '\\'", params![pattern], |r| r.get(0))?;
    let mut stmt = c.prepare_cached(&format!(
        "SELECT {SUMMARY_COLUMNS} FROM scenarios WHERE name LIKE ?1 ESCAPE '\\' ORDER BY id LIMIT ?2 OFFSET ?3"
    ))?;
    let items = stmt.query_map(params![pattern, limit, offset], summary_row)?.collect::<Result<Vec<_>, _>>()?;
    Ok((items, total))
}

/// Up to `limit` revisions numbered above `after`, oldest first (None: no such scenario).
pub fn revisions(c: &Connection, id: i64, after: i64, limit: i64) -> Result<Option<Vec<RevisionInfo>>, StoreError> {
    if summary(c, id)?.is_none() {
        return Ok(None);
    }
    let mut stmt = c.prepare_cached(
        "SELECT revision, name, description, model_version, created_at FROM revisions
         WHERE scenario_id = ?1 AND revision > ?2 ORDER BY revision LIMIT ?3",
    )?;
    let rows = stmt
        .query_map(params![id, after, limit], |r| {
            Ok(RevisionInfo {
                revision: r.get(0)?,
                name: r.get(1)?,
                description: r.get(2)?,
                model_version: r.get(3)?,
                created_at: r.get(4)?,
            })
        })?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Some(rows))
}

/// What [`update`] did.
#[derive(Debug)]
pub enum Updated {
    /// Stored as the next revision.
    Stored(ScenarioSummary),
    NotFound,
    /// The caller edited `stated`, but `latest` is newer: nothing was written.
    Stale {
        stated: i64,
        latest: i64,
    },
}

/// Store `body` as the next revision if the caller edited the latest one (`revision`); a name
/// or description left None keeps the current one.
pub fn update(
    c: &mut Connection,
    client: &super::Writer,
    id: i64,
    revision: i64,
    name: Option<String>,
    description: Option<String>,
    body: &str,
) -> Result<Updated, StoreError> {
    let tx = c.transaction()?;
    let Some(cur) = summary(&tx, id)? else {
        return Ok(Updated::NotFound);
    };
    if revision != cur.revision {
        return Ok(Updated::Stale { stated: revision, latest: cur.revision });
    }
    let name = name.unwrap_or(cur.name);
    let description = description.unwrap_or(cur.description);
    let next = cur.revision + 1;
    super::quota::check(&tx, &client.id, (name.len() + description.len() + body.len()) as i64, client.quota)?;
    let t = now();
    tx.execute(
        "INSERT INTO revisions (scenario_id, revision, name, description, body, model_version, created_at, client)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
        params![id, next, name, description, body, ridelab_model::MODEL_VERSION, t, client.id],
    )?;
    tx.execute(
        "UPDATE scenarios SET name = ?2, description = ?3, latest_revision = ?4, updated_at = ?5 WHERE id = ?1",
        params![id, name, description, next, t],
    )?;
    let summary = summary(&tx, id)?.ok_or_else(|| StoreError::Corrupt(format!("scenario {id} vanished")))?;
    tx.commit()?;
    Ok(Updated::Stored(summary))
}

/// Delete a scenario with its revisions; false if there was none.
pub fn delete(c: &Connection, id: i64) -> Result<bool, StoreError> {
    Ok(c.execute("DELETE FROM scenarios WHERE id = ?1", params![id])? > 0)
}

/// Delete a scenario if its latest revision is `revision` (None: whichever it is), in one
/// transaction: NotFound, Stale (nothing deleted) or Stored (deleted; the summary it had).
pub fn delete_if(c: &mut Connection, id: i64, revision: Option<i64>) -> Result<Updated, StoreError> {
    let tx = c.transaction()?;
    let Some(cur) = summary(&tx, id)? else {
        return Ok(Updated::NotFound);
    };
    if let Some(stated) = revision.filter(|r| *r != cur.revision) {
        return Ok(Updated::Stale { stated, latest: cur.revision });
    }
    tx.execute("DELETE FROM scenarios WHERE id = ?1", params![id])?;
    tx.commit()?;
    Ok(Updated::Stored(cur))
}
