// The Design view: the pressure loop's root locus, and sweeps run as batches on the server,
// set up and shown in the sliders' display units (km/h, Hz, bar), a click loading a variant.
import { state, update, shownModes } from "./state.js";
import { get, set } from "./format.js";
import { sizeCanvas, download } from "./charts.js";
import { drawSweep, drawRobust, sweepValues, sweepGainMargins, fmt } from "./model.js";
import { showTip, hideTip, plotFraction } from "./tooltip.js";
import { robust } from "./runner.js";
import { api } from "./saved.js";
import { setStatus, showError } from "./status.js";
import { syncControls } from "./controls.js";

const $ = (id) => document.getElementById(id);
const defs = () => [...state.tables.sliders.arc, ...state.tables.sliders.scenario.filter((d) => !d.when)];
const defOf = (path) => defs().find((d) => d.path === path);
const axisLabel = (d) => `${d.label} (${d.unit})`;

export function drawLocusView() {
  if (state.view !== "design" || state.present) return;
  const c = $("locus");
  const dpr = sizeCanvas(c);
  try {
    const info = JSON.parse(state.session.drawLocus(c.id, dpr, $("locus-all").checked));
    $("locus-info").textContent =
      `At the current K_f = ${info.gain.toExponential(2)} V·s/Pa (τ = ${info.tau.toPrecision(3)} s) the least-damped pole pair has ζ = ${info.damping.toFixed(2)}. ` +
      "Best damping along each branch (linear pressure loop, valve included): " +
      info.branches.map((b) => `τ = ${b.tau.toPrecision(3)} s → K_f = ${b.best_gain.toExponential(2)}, ζ = ${b.best_damping.toFixed(2)}`).join(" · ") +
      `. The current K_f is ${(info.gain / info.branches[1].best_gain).toFixed(1)}× the best-damping gain at this τ: the presets' K_f was tuned on whole ` +
      `nonlinear runs for the least cab vibration under a ${state.tables.minGainMarginDb} dB gain margin (docs/results.md), and the cab's bounce keeps falling with gain ` +
      "beyond the pressure loop's best damping, until the margin binds.";
  } catch (e) {
    showError(e);
  }
}

// A parameter's default range: its slider's, in the unit the slider shows (written beside
// the fields).
function setRange(p, a, b) {
  const d = defOf($(p).value);
  if (!d || !state.scenario) return;
  $(a).value = Number(d.shownMin.toPrecision(3));
  $(b).value = Number(d.shownMax.toPrecision(3));
  $(a).title = $(b).title = `in ${d.unit}`;
  for (const id of [a, b]) $(`${id}-unit`).textContent = d.unit;
}

// The sweep form's ranges around the current scenario's values.
export function resetSweepRanges() {
  setRange("sw-p1", "sw-a1", "sw-b1");
  setRange("sw-p2", "sw-a2", "sw-b2");
}

// The spectra of the shown modes' runs (Welch PSD, Wk-weighted, transmissibility), with each
// mode's daily exposure A(8) and its ISO 2631-1 health guidance zone for the stated ride time.
export function drawSpectrumView() {
  if (state.view !== "design" || state.present || !state.last) return;
  const c = $("spectrum");
  const dpr = sizeCanvas(c);
  const hours = Number($("sp-hours").value);
  const modes = shownModes();
  try {
    const info = JSON.parse(state.session.drawSpectrum(c.id, $("sp-what").value, modes.join(","), hours, dpr));
    const parts = modes.filter((m) => info[m]).map((m) => {
      const x = info[m].exposure;
      const where = { below: "below", caution: "in", above: "above" }[x.zone] ?? x.zone;
      return `${state.tables.names[m]}: A(8) = ${x.a8.toFixed(2)} m/s² (a_w ${info[m].a_w_from_psd.toFixed(2)} m/s², ${where} the caution zone ` +
        `${x.zone_lower.toFixed(2)}–${x.zone_upper.toFixed(2)} m/s², ${x.eu})`;
    });
    const res = modes.map((m) => info[m]?.resolution).find((r) => r);
    $("sp-info").textContent = `For ${hours} h of such driving a day: ${parts.join(" · ")}. Welch, Hann, resolution ${res?.toFixed(2) ?? "–"} Hz. ` +
      "A bump is one event: its spectrum describes that event; the random road (driveway) is what spectra are for.";
  } catch (e) {
    $("sp-info").textContent = String(e?.message ?? e);
  }
}

function wireSpectrum() {
  $("sp-what").addEventListener("change", drawSpectrumView);
  $("sp-hours").addEventListener("change", drawSpectrumView);
  $("sp-csv").addEventListener("click", () => {
    try {
      const csv = state.session.spectraCsv(shownModes().join(","), Number($("sp-hours").value));
      download(`ridelab-${state.preset.name}-spectra.csv`, new Blob([csv], { type: "text/csv" }));
    } catch (e) {
      showError(e);
    }
  });
}

// ---- Monte Carlo robustness (in the Web Worker) -------------------------------------------
let robustReport = null;

async function runRobust() {
  const samples = Number($("mc-samples").value), seed = Number($("mc-seed").value);
  if (!Number.isInteger(samples) || samples < 4 || samples > 2000) {
    $("mc-info").textContent = "Samples: a whole number from 4 to 2000.";
    return;
  }
  $("mc-run").disabled = true;
  $("mc-progress").value = 0;
  $("mc-info").textContent = `running ${samples} samples × ${state.tables.modes.length} modes…`;
  try {
    const text = await robust(JSON.stringify(state.scenario), JSON.stringify({ samples, seed }), (done, total) => {
      $("mc-progress").value = done / total;
      $("mc-info").textContent = `${done} / ${total} samples`;
    });
    robustReport = text;
    drawRobustView();
  } catch (e) {
    $("mc-info").textContent = String(e?.message ?? e);
  } finally {
    $("mc-run").disabled = false;
  }
}

export function drawRobustView() {
  if (!robustReport || state.view !== "design" || state.present) return;
  const c = $("robust");
  const dpr = sizeCanvas(c);
  try {
    drawRobust(c.id, robustReport, "cabin_acc_rms,pressure_load_rms,iso_aw", dpr);
    const r = JSON.parse(robustReport);
    const pc = (v) => (v == null ? "–" : `${Math.round(100 * v)} %`);
    const cab = r.beats.find((b) => b.metric === "cabin_acc_rms");
    const pl = r.beats.find((b) => b.metric === "pressure_load_rms");
    const failed = Object.entries(r.failed).filter(([, [n]]) => n > 0).map(([m, [n, e]]) => `${state.tables.names[m]}: ${n} failed (${e})`);
    $("mc-info").textContent = `${r.samples} samples (seed ${r.seed}). ARC has less cab vibration than no control in ${pc(cab?.arc_vs_none)} of them ` +
      `and than PRC in ${pc(cab?.arc_vs_prc)}; less load pressure than no control in ${pc(pl?.arc_vs_none)}. ` +
      `PRC beats no control on cab vibration in ${pc(cab?.prc_vs_none)}.` + (failed.length ? ` ${failed.join("; ")}.` : "");
  } catch (e) {
    showError(e);
  }
}

export function fillSweepControls() {
  wireSpectrum();
  $("locus-all").addEventListener("change", drawLocusView);
  $("mc-run").addEventListener("click", runRobust);
  for (const id of ["sw-p1", "sw-p2"]) {
    const sel = $(id);
    for (const d of defs()) sel.append(new Option(axisLabel(d), d.path));
  }
  $("sw-p1").value = "arc.filter_gain";
  $("sw-p2").value = "";
  for (const m of state.tables.metrics) $("sw-metric").append(new Option(`${m.label} (${m.unit})`, m.name));
  $("sw-p1").addEventListener("change", () => setRange("sw-p1", "sw-a1", "sw-b1"));
  $("sw-p2").addEventListener("change", () => setRange("sw-p2", "sw-a2", "sw-b2"));
  $("sw-run").addEventListener("click", runSweep);
  $("sw-metric").addEventListener("change", drawSweepView);
  $("sw-mode").addEventListener("change", drawSweepView);
  $("sweep").addEventListener("click", pickSweep);
  $("sweep").addEventListener("mousemove", hoverSweep);
  $("sweep").addEventListener("mouseleave", hideTip);
}

// An axis as the form gives it (shown units) and as the server takes it (SI).
function sweepAxis(p, a, b, n) {
  const d = defOf($(p).value);
  const shown = { start: Number($(a).value), stop: Number($(b).value), steps: Number($(n).value), log: d.log };
  return { def: d, shown, api: { path: d.path, range: { ...shown, start: shown.start / d.scale, stop: shown.stop / d.scale } } };
}

// An axis's values as the core expands it for the batch (SI; the server's rule, so the chart's
// variants are the batch's), and the reason it cannot be expanded, or null.
function axisSI(ax) {
  const r = ax.api.range;
  return Array.from(sweepValues(r.start, r.stop, r.steps, r.log));
}
const shownValues = (ax) => axisSI(ax).map((v) => v * ax.def.scale);
function rangeProblem(ax) {
  const steps = ax.api.range.steps;
  if (!Number.isInteger(steps) || steps < 2 || steps > 1000) return "steps must be a whole number from 2 to 1000";
  try {
    axisSI(ax);
    return null;
  } catch (e) {
    return e.errors?.[0]?.rule ?? String(e.message ?? e);
  }
}

async function runSweep() {
  const axes = [sweepAxis("sw-p1", "sw-a1", "sw-b1", "sw-n1")];
  if ($("sw-p2").value) axes.push(sweepAxis("sw-p2", "sw-a2", "sw-b2", "sw-n2"));
  for (const ax of axes) {
    const why = rangeProblem(ax);
    if (why) {
      $("sw-info").textContent = `${ax.def.label}: ${why}.`;
      $("sw-info").classList.add("error");
      return;
    }
  }
  $("sw-info").classList.remove("error");
  $("sw-run").disabled = true;
  $("sw-info").textContent = "starting…";
  try {
    // The scenario swept, as sent (the sliders may move while the batch runs).
    const sent = JSON.stringify(state.scenario);
    const started = await api("POST", "/batches", { scenario: JSON.parse(sent), sweep: axes.map((a) => a.api), modes: state.tables.modes });
    const id = started.id;
    await new Promise((resolve) => {
      const es = new EventSource(`/api/batches/${id}/events`);
      const progress = (ev) => {
        const p = JSON.parse(ev.data);
        $("sw-progress").value = p.total ? p.done / p.total : 1;
        $("sw-info").textContent = `${p.done} / ${p.total} runs`;
        if (ev.type === "end") { es.close(); resolve(); }
      };
      es.addEventListener("progress", progress);
      es.addEventListener("end", progress);
      es.onerror = () => { es.close(); resolve(); };
    });
    const batch = await api("GET", `/batches/${id}`);
    if (batch.status !== "done") throw new Error(`batch ${batch.status}`);
    // ARC's gain margin at each variant (the core's design tools): those near or past the
    // pressure loop's stability limit are marked on the charts.
    const margins = Array.from(sweepGainMargins(sent, JSON.stringify(axes.map((a) => ({ path: a.def.path, values: axisSI(a) })))));
    update({ sweep: { axes, batch, margins, picked: null } });
    $("sw-picked").textContent = "Click a point or a cell to load that variant into the live view.";
    const past = margins.filter((m) => m < 0).length, near = margins.filter((m) => m >= 0 && m < state.tables.minGainMarginDb).length;
    $("sw-info").textContent = `batch ${id}: ${batch.total} runs done` +
      (past || near ? `; ARC: ${past} variant(s) past the pressure loop's stability limit (crossed out), ${near} under the ${state.tables.minGainMarginDb} dB margin (ringed)` : "");
  } catch (e) {
    $("sw-info").textContent = e.message;
    setStatus(e.message, true);
  } finally {
    $("sw-run").disabled = false;
  }
}

export function drawSweepView() {
  if (!state.sweep || state.view !== "design" || state.present) return;
  const { axes, batch } = state.sweep;
  const metric = state.tables.metrics.find((m) => m.name === $("sw-metric").value) ?? state.tables.metrics[0];
  const xs = shownValues(axes[0]);
  const ys = axes[1] ? shownValues(axes[1]) : [];
  const value = (variant, mode) => {
    const row = batch.rows.find((r) => r.variant === variant && r.mode === mode);
    return row?.metrics ? row.metrics[metric.name] * metric.scale : null;
  };
  let data;
  const { modes, names } = state.tables;
  const margin = (variant) => {
    const m = state.sweep.margins?.[variant];
    return Number.isFinite(m) ? m : null;
  };
  let margins;
  if (!ys.length) {
    data = modes.map((m) => ({ label: names[m], mode: m, values: xs.map((_, i) => value(i, m)) }));
    margins = xs.map((_, i) => margin(i));
  } else {
    const mode = $("sw-mode").value;
    const vals = [];
    margins = [];
    // Variant index = ix * ny + iy (the first axis varies slowest).
    for (let iy = 0; iy < ys.length; iy++) {
      for (let ix = 0; ix < xs.length; ix++) {
        vals.push(value(ix * ys.length + iy, mode));
        margins.push(margin(ix * ys.length + iy));
      }
    }
    data = [{ label: names[mode], mode, values: vals }];
  }
  const c = $("sweep");
  const dpr = sizeCanvas(c);
  const title = `${metric.label} (${metric.unit})`;
  const spec = {
    title: ys.length ? `${title}, ${names[$("sw-mode").value]}: blue low, amber high` : title,
    x_label: axisLabel(axes[0].def), y_label: ys.length ? axisLabel(axes[1].def) : title, z_label: title,
    xs, ys, data, log_x: !ys.length && axes[0].shown.log, picked: state.sweep.picked ?? null, margins,
  };
  try {
    sweepDrawn = { ...JSON.parse(drawSweep(c.id, JSON.stringify(spec), dpr)), dpr };
  } catch (e) {
    showError(e);
  }
}

// Where the sweep chart was drawn (the core's SweepDrawn), for mapping a click to a variant.
let sweepDrawn = null;

// The variant under a pointer: [ix] on lines, [ix, iy] on a heatmap (null off the plot).
function variantAt(ev) {
  if (!state.sweep || !sweepDrawn) return null;
  const { axes } = state.sweep;
  const d = sweepDrawn;
  const f = plotFraction(ev, d);
  if (!f) return null;
  const xAt = d.x_range[0] + f.fx * (d.x_range[1] - d.x_range[0]);
  const yAt = d.y_range[0] + f.fy * (d.y_range[1] - d.y_range[0]);
  const xs = shownValues(axes[0]);
  const ys = axes[1] ? shownValues(axes[1]) : [];
  const clampI = (i, n) => Math.min(n - 1, Math.max(0, i));
  if (ys.length) return [clampI(Math.round(xAt), xs.length), clampI(Math.round(yAt), ys.length)];
  // The nearest swept value on the (log) axis.
  const t = (x) => (axes[0].shown.log ? Math.log10(x) : x);
  return [xs.reduce((best, x, i) => (Math.abs(t(x) - xAt) < Math.abs(t(xs[best]) - xAt) ? i : best), 0)];
}

// Hovering a sweep point or cell: its settings, each mode's metric there, and ARC's margin.
function hoverSweep(ev) {
  const at = variantAt(ev);
  if (!at) return hideTip();
  const { axes, batch } = state.sweep;
  const metric = state.tables.metrics.find((m) => m.name === $("sw-metric").value) ?? state.tables.metrics[0];
  const [ix, iy] = at;
  const xs = shownValues(axes[0]);
  const ys = axes[1] ? shownValues(axes[1]) : [];
  const variant = ys.length ? ix * ys.length + iy : ix;
  const lines = [`${axes[0].def.label} = ${fmt(xs[ix], 3)} ${axes[0].def.unit}`];
  if (ys.length) lines.push(`${axes[1].def.label} = ${fmt(ys[iy], 3)} ${axes[1].def.unit}`);
  const modes = ys.length ? [$("sw-mode").value] : state.tables.modes;
  for (const m of modes) {
    const row = batch.rows.find((r) => r.variant === variant && r.mode === m);
    const v = row?.metrics ? `${fmt(row.metrics[metric.name] * metric.scale, 3)} ${metric.unit}` : row?.error ? `failed: ${row.error}` : "–";
    lines.push(`${state.tables.names[m]}: ${metric.label} ${v}`);
  }
  const margin = state.sweep.margins?.[variant];
  if (Number.isFinite(margin)) {
    const note = margin < 0 ? " (past the stability limit)" : margin < state.tables.minGainMarginDb ? ` (under ${state.tables.minGainMarginDb} dB)` : "";
    lines.push(`ARC's gain margin: ${fmt(margin, 1)} dB${note}`);
  }
  showTip(ev, lines);
}

function pickSweep(ev) {
  const at = variantAt(ev);
  if (!at) return;
  const { axes } = state.sweep;
  const xs = shownValues(axes[0]);
  const ys = axes[1] ? shownValues(axes[1]) : [];
  const [ix, iy] = at;
  const picked = [ix];
  set(state.scenario, axes[0].def.path, axisSI(axes[0])[ix]);
  let text = `${axes[0].def.label} = ${xs[ix].toPrecision(4)} ${axes[0].def.unit}`;
  if (ys.length) {
    picked.push(iy);
    set(state.scenario, axes[1].def.path, axisSI(axes[1])[iy]);
    text += `, ${axes[1].def.label} = ${ys[iy].toPrecision(4)} ${axes[1].def.unit}`;
  }
  $("sw-picked").textContent = `Loaded into the live view: ${text}.`;
  syncControls();
  update({ scenario: state.scenario, sweep: { ...state.sweep, picked } });
  setStatus(`Loaded the variant ${text} into the live view.`);
}
