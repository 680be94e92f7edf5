//! Where a request's scenario comes from (an inline body, a stored scenario or a preset, then
//! dotted-path overrides), resolved to one validated scenario by the model's one rule.

use crate::error::{ApiError, ApiResult};
use ridelab_model::{presets, Scenario};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Where a request's scenario comes from: exactly one of an inline body, a stored scenario
/// (latest or a given revision) or a preset; then optional dotted-path overrides.
#[derive(Debug, Default, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSource {
    /// An inline scenario (any subset; missing fields take the defaults).
    #[serde(default)]
    #[schemars(with = "Option<ridelab_model::Scenario>")]
    pub scenario: Option<serde_json::Value>,
    /// A stored scenario's id.
    #[serde(default)]
    pub scenario_id: Option<i64>,
    /// With scenario_id: the revision (default: the latest).
    #[serde(default)]
    pub revision: Option<i64>,
    /// A built-in preset's name.
    #[serde(default)]
    pub preset: Option<String>,
    /// Dotted-path overrides applied last, e.g. {"sim.dt": 0.0005}.
    #[serde(default)]
    pub set: BTreeMap<String, serde_json::Value>,
}

/// Turn JSON override values into the core's (path, text) form.
pub fn overrides(map: &BTreeMap<String, serde_json::Value>) -> Vec<(String, String)> {
    map.iter().map(|(k, v)| (k.clone(), v.to_string())).collect()
}

impl ScenarioSource {
    /// Its fields' names, as they appear in a request body.
    pub const FIELDS: [&'static str; 5] = ["scenario", "scenario_id", "revision", "preset", "set"];

    /// Resolve to a validated scenario (reads the store for scenario_id).
    pub async fn resolve(&self, db: &crate::db::Db, prefix: &str) -> ApiResult<Scenario> {
        if self.scenario.as_ref().is_some_and(|v| !v.is_object()) {
            return Err(ApiError::field(format!("{prefix}scenario").trim_start_matches('.'), "must be a JSON object"));
        }
        // Exactly one source: none given names `preset` (the usual one); several, each sent.
        let sent: Vec<&str> = [
            ("scenario", self.scenario.is_some()),
            ("scenario_id", self.scenario_id.is_some()),
            ("preset", self.preset.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect();
        if sent.len() != 1 {
            let rule = "give exactly one of `scenario`, `scenario_id` or `preset`";
            return Err(ApiError::Invalid(if sent.is_empty() {
                vec![ridelab_model::FieldError {
                    path: format!("{prefix}preset"),
                    rule: format!("{rule} (none was given)"),
                }]
            } else {
                sent.iter()
                    .map(|name| ridelab_model::FieldError {
                        path: format!("{prefix}{name}"),
                        rule: format!("{rule} (sent: {})", sent.join(", ")),
                    })
                    .collect()
            }));
        }
        if self.revision.is_some() && self.scenario_id.is_none() {
            return Err(ApiError::field(format!("{prefix}revision"), "needs `scenario_id`"));
        }
        // The base, then (for an inline or stored scenario) that scenario over the defaults,
        // then the overrides: one resolution, validated once (ridelab_model::resolve).
        let (base, patch) = if let Some(v) = &self.scenario {
            (Scenario::default(), Some(v))
        } else if let Some(id) = self.scenario_id {
            let rev = self.revision;
            let stored = db.call(move |c| crate::db::scenarios::revision(c, id, rev)).await?.ok_or_else(|| {
                ApiError::NotFound(match rev {
                    Some(n) => format!("scenario {id} revision {n}"),
                    None => format!("scenario {id}"),
                })
            })?;
            // A stored scenario is a whole one, the base the overrides go over (none of its
            // fields was sent by this request: an error is the overrides').
            let stored_value: serde_json::Value =
                serde_json::from_str(stored.scenario.get()).map_err(ApiError::internal)?;
            let base = ridelab_model::scenario_from_value(stored_value)
                .map_err(|e| ApiError::Invalid(e.prefixed(&format!("{prefix}scenario.")).errors))?;
            (base, None)
        } else {
            let name = self.preset.as_deref().unwrap_or_default();
            let p = presets::preset(name).ok_or_else(|| {
                ApiError::field(
                    format!("{prefix}preset"),
                    format!(
                        "unknown preset `{name}`; known: {}",
                        presets::PRESETS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
                    ),
                )
            })?;
            (p, None)
        };
        ridelab_model::resolve(&base, patch, &overrides(&self.set))
            .map_err(|e| ApiError::Invalid(e.prefixed(&format!("{prefix}scenario."), &format!("{prefix}set.")).errors))
    }
}
