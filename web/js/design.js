// The Design view: the pressure loop's root locus, and sweeps run as batches on the server,
// set up and shown in the sliders' display units (km/h, Hz, bar), a click loading a variant.
import { state, update } from "./state.js";
import { get, set, axisValues, rangeProblem } from "./format.js";
import { sizeCanvas } from "./charts.js";
import { drawSweep } from "./model.js";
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
    const info = JSON.parse(state.session.drawLocus(c.id, dpr));
    $("locus-info").textContent = "Best damping of the pressure loop (linear design, valve included): " +
      info.map((b) => `τ = ${b.tau.toPrecision(3)} s → K_f = ${b.best_gain.toExponential(2)} V·s/Pa, ζ = ${b.best_damping.toFixed(2)}`).join(" · ");
  } catch (e) {
    showError(e);
  }
}

// A parameter's default range: the current value ÷3 to ×3, in its shown unit, inside the
// slider's range.
function setRange(p, a, b) {
  const d = defOf($(p).value);
  if (!d || !state.scenario) return;
  const shown = get(state.scenario, d.path) * d.scale;
  const lo = Math.max(d.shownMin, shown / 3), hi = Math.min(d.shownMax, shown === 0 ? d.shownMax : shown * 3);
  $(a).value = Number(lo.toPrecision(3));
  $(b).value = Number(hi.toPrecision(3));
  $(a).title = $(b).title = `in ${d.unit}`;
}

// The sweep form's ranges around the current scenario's values.
export function resetSweepRanges() {
  setRange("sw-p1", "sw-a1", "sw-b1");
  setRange("sw-p2", "sw-a2", "sw-b2");
}

export function fillSweepControls() {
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
}

// An axis as the form gives it (shown units) and as the server takes it (SI).
function sweepAxis(p, a, b, n) {
  const d = defOf($(p).value);
  const shown = { start: Number($(a).value), stop: Number($(b).value), steps: Number($(n).value), log: d.log };
  return { def: d, shown, api: { path: d.path, range: { ...shown, start: shown.start / d.scale, stop: shown.stop / d.scale } } };
}

async function runSweep() {
  const axes = [sweepAxis("sw-p1", "sw-a1", "sw-b1", "sw-n1")];
  if ($("sw-p2").value) axes.push(sweepAxis("sw-p2", "sw-a2", "sw-b2", "sw-n2"));
  for (const ax of axes) {
    const why = rangeProblem(ax.shown);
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
    const started = await api("POST", "/batches", { scenario: state.scenario, sweep: axes.map((a) => a.api), modes: state.tables.modes });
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
    update({ sweep: { axes, batch } });
    $("sw-info").textContent = `batch ${id}: ${batch.total} runs done`;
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
  const xs = axisValues(axes[0].shown);
  const ys = axes[1] ? axisValues(axes[1].shown) : [];
  const value = (variant, mode) => {
    const row = batch.rows.find((r) => r.variant === variant && r.mode === mode);
    return row?.metrics ? row.metrics[metric.name] * metric.scale : null;
  };
  let data;
  const { modes, names } = state.tables;
  if (!ys.length) {
    data = modes.map((m) => ({ label: names[m], mode: m, values: xs.map((_, i) => value(i, m)) }));
  } else {
    const mode = $("sw-mode").value;
    const vals = [];
    // Variant index = ix * ny + iy (the first axis varies slowest).
    for (let iy = 0; iy < ys.length; iy++) for (let ix = 0; ix < xs.length; ix++) vals.push(value(ix * ys.length + iy, mode));
    data = [{ label: names[mode], mode, values: vals }];
  }
  const c = $("sweep");
  const dpr = sizeCanvas(c);
  const title = `${metric.label} (${metric.unit})`;
  const spec = {
    title: ys.length ? `${title}, ${names[$("sw-mode").value]}: blue low, amber high` : title,
    x_label: axisLabel(axes[0].def), y_label: ys.length ? axisLabel(axes[1].def) : title,
    xs, ys, data, log_x: !ys.length && axes[0].shown.log,
  };
  try { drawSweep(c.id, JSON.stringify(spec), dpr); } catch (e) { showError(e); }
}

function pickSweep(ev) {
  if (!state.sweep) return;
  const { axes } = state.sweep;
  const c = ev.currentTarget;
  const r = c.getBoundingClientRect();
  const left = 70, right = 30, top = 30, bottom = 42;
  const fx = (ev.clientX - r.left - left) / (r.width - left - right);
  const fy = 1 - (ev.clientY - r.top - top) / (r.height - top - bottom);
  const xs = axisValues(axes[0].shown);
  const ys = axes[1] ? axisValues(axes[1].shown) : [];
  let ix = ys.length ? Math.floor(fx * xs.length) : Math.round(fx * (xs.length - 1));
  ix = Math.min(xs.length - 1, Math.max(0, ix));
  set(state.scenario, axes[0].def.path, xs[ix] / axes[0].def.scale);
  let text = `${axes[0].def.label} = ${xs[ix].toPrecision(4)} ${axes[0].def.unit}`;
  if (ys.length) {
    const iy = Math.min(ys.length - 1, Math.max(0, Math.floor(fy * ys.length)));
    set(state.scenario, axes[1].def.path, ys[iy] / axes[1].def.scale);
    text += `, ${axes[1].def.label} = ${ys[iy].toPrecision(4)} ${axes[1].def.unit}`;
  }
  syncControls();
  update({ scenario: state.scenario });
  setStatus(`Loaded the variant ${text} into the live view.`);
}
