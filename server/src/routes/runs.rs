//! /api/runs: one scenario, several modes, the same report as `ridelab run`.

use crate::error::{ApiError, ApiResult};
use crate::extract::ApiSourced;
use crate::state::AppState;
use axum::http::{header, HeaderName, HeaderValue};
use axum::response::IntoResponse;
use ridelab_model::sim::{assemble, mode_parts, part_key, report_key, ModePart};
use ridelab_model::{Mode, ReportOptions};
use serde::Deserialize;
use std::sync::Arc;

fn default_modes() -> Vec<Mode> {
    Mode::DEFAULT.to_vec()
}
fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RunOptions {
    /// Modes to run (default: every mode, `Mode::DEFAULT`).
    #[serde(default = "default_modes")]
    pub modes: Vec<Mode>,
    /// Include the series (default true, as `ridelab run`).
    #[serde(default = "yes")]
    pub series: bool,
    /// Keep every k-th output sample (default 1).
    #[serde(default = "one")]
    pub decimate: usize,
    /// A measured run as CSV text (columns t and any of cabin_acc, p_a, p_b, boom_angle;
    /// optional speed, road): its speed and road define the run, and the report adds
    /// `measured`, each mode's fit to it (RMS error, correlation, peak timing).
    #[serde(default)]
    pub measured: Option<String>,
    /// A daily ride time, h (above 0, at most 24): the report adds `spectra`, each mode's cab
    /// acceleration PSD (Welch), its Wk-weighted PSD, the road-to-cab transmissibility and the
    /// ISO 2631-1 daily exposure A(8) with its health guidance zone (docs/model.md §18).
    #[serde(default)]
    pub spectra: Option<f64>,
}

pub(crate) async fn run(
    axum::extract::State(st): axum::extract::State<AppState>,
    client: crate::client::Client,
    ApiSourced(src, req): ApiSourced<RunOptions>,
) -> ApiResult<impl IntoResponse> {
    let s = src.resolve(&st.db, "").await?;
    let measured = match &req.measured {
        Some(csv) => Some(
            ridelab_model::measured::Measured::from_csv(csv).map_err(|e| ApiError::field("measured", e.to_string()))?,
        ),
        None => None,
    };
    let s = match &measured {
        Some(m) => {
            let s = ridelab_analysis::calibrate::scenario_for(&s, m);
            ridelab_model::validate(&s).map_err(|e| {
                ApiError::Invalid(
                    e.errors
                        .into_iter()
                        .map(|f| ridelab_model::FieldError {
                            path: "measured".into(),
                            rule: format!("the run it defines has `{}`, which {}", f.path, f.rule),
                        })
                        .collect(),
                )
            })?;
            s
        }
        None => s,
    };
    let modes = super::unique_modes(req.modes)?;
    let opts = ReportOptions::checked(req.series, req.decimate, req.spectra).map_err(|e| ApiError::Invalid(vec![e]))?;
    let kept = opts.keeps_series(measured.is_some());
    // Too many samples: fewer series would help only if nothing else needs them.
    let hint = if req.series && !kept_without_series(&opts, measured.is_some()) {
        " or ask for \"series\": false"
    } else {
        ""
    };
    let cost = crate::limits::check_run(&st.config, &s, modes.len(), kept.then_some(hint), "scenario.", "")?;
    let scenario_bytes = serde_json::to_vec(&s).map_err(ApiError::internal)?.len();
    let answer = crate::limits::answer_bound(
        cost,
        modes.len(),
        kept,
        req.measured.as_ref().map_or(0, |m| m.len()),
        scenario_bytes,
    );
    if !st.runs.answer_fits(answer) {
        return Err(ApiError::Limit {
            path: "scenario.sim.output_dt".into(),
            detail: format!(
                "this run's answer may take {} MiB, more than this server's room for answers of {} MiB \
                 (--max-answer-mib); raise sim.output_dt{hint}",
                answer.div_ceil(1 << 20),
                st.config.max_answer_bytes >> 20
            ),
        });
    }
    // The report is a function of the resolved scenario, the modes and the options (and the
    // model version, fixed for the process): that is the cache key. Each mode's part is a
    // function of that mode's inputs alone: the parts' keys.
    let caching = st.config.run_cache_bytes > 0;
    let key = caching.then(|| report_key(&s, &modes, opts, measured.as_ref()));
    let computed = std::sync::Mutex::new(None::<Vec<Mode>>);
    let compute = async {
        // Room for the answer before anything of it is made (parts reused from the cache are
        // copied into it too); the answer's bytes hold it.
        let booking = st.runs.book(client, answer).await?;
        let mut parts: Vec<Option<Arc<ModePart>>> = vec![None; modes.len()];
        let mut keys = Vec::new();
        if caching {
            for (i, &m) in modes.iter().enumerate() {
                let k = part_key(&s, m, opts, measured.as_ref());
                parts[i] = st.part_cache.get(&k).await;
                keys.push(k);
            }
        }
        let missing: Vec<Mode> = modes.iter().zip(&parts).filter(|(_, p)| p.is_none()).map(|(m, _)| *m).collect();
        *computed.lock().unwrap() = Some(missing.clone());
        if !missing.is_empty() {
            let (sc, ms, meas) = (s.clone(), missing.clone(), measured.clone());
            let fresh = st
                .runs
                .run(client, move |cancel| mode_parts(&sc, &ms, opts, meas.as_ref(), Some(cancel)))
                .await?
                .map_err(|e| ApiError::RunFailed(e.to_string()))?;
            let mut fresh = fresh.into_iter().map(Arc::new);
            for (i, slot) in parts.iter_mut().enumerate() {
                if slot.is_none() {
                    let p = fresh.next().expect("a part per missing mode");
                    // (A part the cache could not keep is not offered: it would be copied
                    // into the report instead of moved.)
                    if caching && st.part_fits(&p) {
                        st.part_cache.insert(keys[i].clone(), p.clone()).await;
                    }
                    *slot = Some(p);
                }
            }
        }
        // A part no cache holds is moved into the report, not copied.
        let parts: Vec<(Mode, ModePart)> = modes
            .iter()
            .zip(parts)
            .map(|(m, p)| (*m, Arc::try_unwrap(p.expect("every part")).unwrap_or_else(|p| ModePart::clone(&p))))
            .collect();
        // Off the async workers (a large answer takes a second to write out), the booking
        // with it; given up if this request is dropped meanwhile (its client gone), at the
        // writing's next piece, and the booking with it.
        let sc = s.clone();
        let cancel = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let _cancel_when_dropped = crate::jobs::compute::CancelOnDrop(cancel.clone());
        tokio::task::spawn_blocking(move || {
            let mut out = crate::jobs::compute::UnlessCancelled { bytes: Vec::with_capacity(128), cancel: &cancel };
            serde_json::to_writer(&mut out, &assemble(&sc, parts)).map(|()| {
                let mut json = out.bytes;
                json.shrink_to_fit();
                booking.hold(json)
            })
        })
        .await
        .map_err(ApiError::internal)?
        .map_err(ApiError::internal)
    };
    let body = match key {
        None => compute.await?,
        Some(key) => {
            let body =
                st.run_cache.try_get_with(key.clone(), compute).await.map_err(|e: Arc<ApiError>| e.as_ref().clone())?;
            // An answer larger than the cache would go only at the cache's next upkeep (its
            // pending writes hold it until some later request), with its memory and its room
            // for answers: out at once.
            if (key.len() + body.len()) as u64 > st.config.run_cache_bytes {
                st.run_cache.invalidate(&key).await;
                st.run_cache.run_pending_tasks().await;
            }
            body
        }
    };
    // `miss`: a mode was run for this request; `reused`: assembled from the runs of earlier
    // requests (each mode's inputs equal); `hit`: the bytes of an earlier equal request.
    let ran = computed.into_inner().unwrap();
    let cache = match &ran {
        None => "hit",
        Some(m) if m.is_empty() => "reused",
        Some(_) => "miss",
    };
    let ran_names = ran.unwrap_or_default().iter().map(|m| m.name()).collect::<Vec<_>>().join(",");
    Ok((
        [
            (header::CONTENT_TYPE, HeaderValue::from_static("application/json")),
            (CACHE_HEADER, HeaderValue::from_static(cache)),
            (RAN_HEADER, HeaderValue::from_str(&ran_names).map_err(ApiError::internal)?),
        ],
        body,
    ))
}

/// Whether the series are kept for something other than the answer's own series (the
/// spectra or a measured run's fit), so that leaving them out would not make a run smaller.
fn kept_without_series(opts: &ReportOptions, measured: bool) -> bool {
    ReportOptions { series: false, ..*opts }.keeps_series(measured)
}

/// Response header naming the modes run for this request (comma-separated; empty when every
/// mode's run was reused).
pub const RAN_HEADER: HeaderName = HeaderName::from_static("x-ridelab-ran");

/// Response header saying whether a run was computed (`miss`) or answered from the cache
/// of earlier identical requests (`hit`).
pub const CACHE_HEADER: HeaderName = HeaderName::from_static("x-ridelab-cache");
