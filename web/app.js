// RideLab browser app. The model runs in WASM (wasm-core): a cheap update (up to 10 simulated
// seconds to re-run: one mode of a 10-s run, a few ms) runs on the page, where it redraws
// soonest; more goes to a Web Worker (worker.js), so the page never freezes. Charts are drawn by plotters on the canvases from
// the page's own WASM Session, into which the worker's runs are loaded; this file wires the
// controls, the metric cards and the side view.
import init, { presetsJson, modesJson, metricsJson, tunablesJson, modelVersion, Session, drawSweep } from "./pkg/ridelab_core.js";

// Modes, their labels and colours: filled from the model's one table (MODES in sim.rs) at start.
const MODES = [];
const NAMES = {};
const COLORS = {};

function loadModes() {
  for (const m of JSON.parse(modesJson())) {
    MODES.push(m.name);
    NAMES[m.name] = m.label;
    COLORS[m.name] = m.css;
    document.documentElement.style.setProperty(`--${m.name}`, m.css);
    for (const el of document.querySelectorAll(`[data-mode-label="${m.name}"]`)) el.textContent = m.label;
    for (const el of document.querySelectorAll(`[data-mode-title="${m.name}"]`)) el.title = m.description;
  }
}
const CHARTS = ["cabin", "pressure", "boom", "valve", "road"];

// Sliders: dotted path into the scenario, display scale (shown = stored × scale), log axis;
// from the model's one table (TUNABLES in tunables.rs) at start. A log slider moves the
// shown value's log10.
const SCENARIO_SLIDERS = [];
const ARC_SLIDERS = [];

function loadTunables() {
  for (const d of JSON.parse(tunablesJson())) {
    const def = {
      path: d.path, label: d.label, unit: d.unit, scale: d.scale, step: d.step, digits: d.digits,
      log: d.log, when: d.when ?? undefined,
      min: d.log ? Math.log10(d.min) : d.min, max: d.log ? Math.log10(d.max) : d.max,
    };
    (d.group === "arc" ? ARC_SLIDERS : SCENARIO_SLIDERS).push(def);
  }
}

// The metrics shown as cards (and offered in the sweep heatmap): [name, label, display unit,
// display scale, help], from the model's one table (METRICS in metrics.rs) at start.
const METRICS = [];

function loadMetrics() {
  for (const m of JSON.parse(metricsJson())) {
    if (m.card) METRICS.push([m.name, m.label, m.display_unit, m.display_scale, `${m.help} (${m.sign})`]);
  }
}

const $ = (id) => document.getElementById(id);
const status = $("status");
let session;
let presets = [];
let preset;               // the chosen preset's entry
let scenario;             // the current scenario (object)
let last = null;          // the last session.run result
let cursor = NaN;         // chart cursor, s
let dirty = false;
let framePending = false;
let inFlight = false;      // a run is computing
let worker = null;         // the worker runner, once its model has loaded (null: none yet/failed)
// Work (simulated seconds to compute: modes to re-run × run duration) up to which an update
// runs on the page: one mode of a 10-s run, about 7 ms of WASM here. More goes to the worker.
// Measured run times would be a worse guide: a cold first run, or a slow run in the worker,
// would push cheap updates off the page for good.
const PAGE_BUDGET_SIM_S = 10;

function setStatus(text, error = false) {
  status.textContent = text;
  status.classList.toggle("error", error);
}

function get(obj, path) {
  return path.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj);
}
function set(obj, path, value) {
  const keys = path.split(".");
  const lastKey = keys.pop();
  const target = keys.reduce((o, k) => o[k], obj);
  target[lastKey] = value;
}
const clone = (o) => JSON.parse(JSON.stringify(o));

function fmt(v, digits) {
  if (!Number.isFinite(v)) return "–";
  if (Math.abs(v) !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5)) return v.toExponential(2);
  return v.toFixed(digits);
}

// ---- controls ----------------------------------------------------------------------------
function toSlider(def, stored) {
  const shown = stored * (def.scale ?? 1);
  return def.log ? Math.log10(shown) : shown;
}
function fromSlider(def, sliderValue) {
  const shown = def.log ? 10 ** sliderValue : sliderValue;
  return shown / (def.scale ?? 1);
}

function buildSliders(container, defs) {
  container.replaceChildren();
  for (const def of defs) {
    const id = "s-" + def.path.replaceAll(".", "-");
    const wrap = document.createElement("div");
    wrap.className = "slider";
    wrap.dataset.path = def.path;
    wrap.innerHTML = `<div class="top"><label for="${id}">${def.label}</label>
      <span><output id="${id}-out" for="${id}"></output> <span class="unit">${def.unit}</span>
      <button class="reset" type="button" title="Reset to the preset's value" aria-label="Reset ${def.label}">↺</button></span></div>
      <input type="range" id="${id}" min="${def.min}" max="${def.max}" step="${def.step}">`;
    const input = wrap.querySelector("input");
    input.addEventListener("input", () => {
      set(scenario, def.path, fromSlider(def, Number(input.value)));
      showValue(def);
      schedule();
    });
    wrap.querySelector(".reset").addEventListener("click", () => {
      set(scenario, def.path, get(preset.scenario, def.path));
      syncControls();
      schedule();
    });
    container.append(wrap);
  }
}

function showValue(def) {
  const id = "s-" + def.path.replaceAll(".", "-");
  const v = get(scenario, def.path);
  const out = $(id + "-out");
  if (out) out.textContent = v === undefined ? "–" : fmt(v * (def.scale ?? 1), def.digits);
}

function syncControls() {
  const kind = scenario.road.front.kind;
  for (const def of [...SCENARIO_SLIDERS, ...ARC_SLIDERS]) {
    const id = "s-" + def.path.replaceAll(".", "-");
    const input = $(id);
    const wrap = input.closest(".slider");
    const applies = !def.when || def.when === kind;
    wrap.hidden = !applies;
    if (!applies) continue;
    input.value = toSlider(def, get(scenario, def.path));
    showValue(def);
  }
  $("road-class-row").hidden = kind !== "iso8608";
  if (kind === "iso8608") $("road-class").value = scenario.road.front.class;
  $("filter-kind").value = scenario.arc.filter;
  $("pd-enabled").checked = scenario.arc.pd_enabled;
}

function shownModes() {
  return MODES.filter((m) => $("show-" + m).checked);
}

// ---- running and drawing -----------------------------------------------------------------
// Input-to-redrawn latency of each frame, ms (read by the browser benchmark).
window.__latency = [];
let firstInput = 0;
let lastFrameEnd = -Infinity;

// An input after a quiet spell runs at once; inputs that follow within a frame are coalesced
// into one run on the next animation frame, so a drag never queues stale work.
function schedule() {
  if (!dirty) firstInput = performance.now();
  dirty = true;
  if (framePending) return;
  if (performance.now() - lastFrameEnd > 8) {
    frame();
    return;
  }
  framePending = true;
  requestAnimationFrame(frame);
}

// Runners compute the modes the page's session lacks (`stale`) and leave them in it; the
// page's session then gives the summary, reusing every run. `run` resolves to {ms}.

// In a module Web Worker: the worker runs the stale modes in its own session and sends them
// back packed (or their errors); they load into the page's session. Any rejection means the
// worker itself failed (the page validated the scenario; run failures come back as errors).
// `onReady` is called once the worker's model has loaded.
function workerRunner(onReady) {
  const w = new Worker(new URL("./worker.js", import.meta.url), { type: "module" });
  const waiting = new Map();
  let next = 0;
  const runner = {
    kind: "worker",
    run(scenarioJson, stale) {
      const id = next++;
      return new Promise((resolve, reject) => {
        waiting.set(id, { resolve, reject });
        w.postMessage({ id, scenario: scenarioJson, modes: stale.join(",") });
      }).then(({ runs, errors, ms }) => {
        for (const m of stale) {
          if (runs[m]) session.loadRun(m, runs[m]);
          else session.failRun(m, errors[m] ?? "no result");
        }
        // Every run is in the page's session now: the summary computes nothing.
        return { ms, summary: JSON.parse(session.run(MODES.join(","))) };
      });
    },
    stop() { w.terminate(); },
  };
  w.onmessage = (ev) => {
    if (ev.data.ready) return onReady(runner);
    const { id, error } = ev.data;
    const x = waiting.get(id);
    if (!x) return;
    waiting.delete(id);
    if (error !== undefined) x.reject(new Error(error));
    else x.resolve(ev.data);
  };
  const fail = (what) => {
    for (const x of waiting.values()) x.reject(new Error(what));
    waiting.clear();
  };
  w.onerror = (ev) => fail(ev.message ?? "error");
  w.onmessageerror = () => fail("a message could not be read");
  return runner;
}

// On the page, in the drawing session itself (its scenario is already set by `frame`): one
// call runs the stale modes and returns the summary of all.
const page = {
  kind: "page",
  async run(_scenarioJson, _stale) {
    const t0 = performance.now();
    const summary = JSON.parse(session.run(MODES.join(",")));
    return { ms: performance.now() - t0, summary };
  },
};

function frame() {
  framePending = false;
  if (!dirty || inFlight) return; // a run in flight picks the latest inputs up when it ends
  dirty = false;
  const json = JSON.stringify(scenario);
  let stale;
  try {
    // Validates here too (a bad value is reported at once) and says which runs it leaves stale.
    stale = session.setScenario(json).split(",").filter(Boolean);
  } catch (e) {
    lastFrameEnd = performance.now();
    return showError(e);
  }
  // Where to run: on the page if the work (modes to re-run × duration) is small, or if there
  // is no worker.
  const work = stale.length * scenario.sim.duration;
  const runner = worker && work > PAGE_BUDGET_SIM_S ? worker : page;
  inFlight = true;
  const roadInputs = JSON.stringify([scenario.road, scenario.vehicle, scenario.sim]);
  runner.run(json, stale).then(
    ({ ms, summary }) => {
      try {
        show(summary, stale, ms, runner.kind, roadInputs);
      } catch (e) {
        showError(e);
      }
    },
    (e) => {
      if (runner === worker) {
        worker.stop();
        worker = null;
        setStatus(`The simulation worker failed (${e.message}); running on the page instead.`, true);
        dirty = true;
      } else {
        showError(e);
      }
    },
  ).finally(() => {
    inFlight = false;
    lastFrameEnd = performance.now();
    if (dirty) frame();
  });
}

// The runs the charts show were computed for these inputs (the road chart's part of them).
let shownRoadInputs = "";

// A finished update: the summary from the page's session (every run reused), then cards and
// charts. `stale`: the modes that were computed for it, `ms` how long that took.
// `roadInputs`: the road, machine and time base the runs were computed for (the scenario
// object may have moved on while a run was in the worker).
function show(result, stale, ms, where, roadInputs) {
  const t1 = performance.now();
  result.recomputed = stale;
  shownRoadInputs = roadInputs;
  last = result;
  renderCards();
  renderMeasured();
  drawCharts();
  if (!$("demo-view").hidden) drawDemo();
  if (!$("design-view").hidden) drawLocusView();
  const t2 = performance.now();
  const failed = MODES.filter((m) => last.results[m].error);
  if (failed.length) {
    setStatus(failed.map((m) => `${NAMES[m]}: ${last.results[m].error}`).join(" · "), true);
  } else {
    const re = last.recomputed.length ? `re-ran ${last.recomputed.map((m) => NAMES[m]).join(", ")}` : "reused every run";
    const place = where === "worker" ? " (in the background)" : "";
    setStatus(`${re} in ${ms.toFixed(1)} ms${place}, drew in ${(t2 - t1).toFixed(1)} ms`);
  }
  updateShareLink();
  window.__latency.push({ total: performance.now() - firstInput, run: ms, draw: t2 - t1, where });
}

// The model's errors are Errors with `kind` and, for a scenario, `errors: [{path, rule}]`.
function showError(e) {
  let text = String(e?.message ?? e);
  if (e?.kind === "invalid_scenario" && e.errors?.length) {
    text = "Invalid value: " + e.errors.map((x) => `${x.path} ${x.rule}`).join("; ");
  }
  setStatus(text, true);
}

// Wheels off the ground: a regime the thesis's bilateral tires could not enter, where the
// reductions swing with bump height and speed. Named with each shown mode's airborne times.
function renderLiftOff() {
  const box = $("liftoff");
  const parts = [];
  for (const m of shownModes()) {
    const x = last.results[m]?.metrics;
    if (x && (x.airborne_time_front > 0 || x.airborne_time_rear > 0)) {
      parts.push(`${NAMES[m]}: front ${x.airborne_time_front.toFixed(2)} s, rear ${x.airborne_time_rear.toFixed(2)} s`);
    }
  }
  box.hidden = parts.length === 0;
  box.textContent = parts.length
    ? `⚠ Wheels leave the ground (airborne time, ${parts.join("; ")}). The thesis's model could not lift off: compare reductions with care.`
    : "";
}

function renderCards() {
  renderLiftOff();
  const box = $("cards");
  box.replaceChildren();
  for (const [key, title, unit, scale, help] of METRICS) {
    const card = document.createElement("div");
    card.className = "card";
    card.title = help;
    card.dataset.metric = key;
    let rows = "";
    for (const m of shownModes()) {
      const r = last.results[m];
      const v = r.metrics ? r.metrics[key] * scale : NaN;
      const red = last.reductions[m]?.[key];
      const redText = red === undefined || key.startsWith("boom") ? "" : `${red > 0 ? "+" : ""}${red.toFixed(1)} %`;
      const cls = red === undefined ? "" : red < 0 ? "better" : "worse";
      rows += `<span class="m ${m}">${NAMES[m]}</span><span class="v" data-mode="${m}">${fmt(v, 3)}</span><span class="r ${cls}">${redText}</span>`;
    }
    card.innerHTML = `<h3>${title} <span class="unit">(${unit})</span></h3><div class="vals">${rows}</div>`;
    box.append(card);
  }
}

function sizeCanvas(c) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.round(c.clientWidth * dpr);
  const h = Math.round(c.clientHeight * dpr);
  if (c.width !== w || c.height !== h) {
    c.width = w;
    c.height = h;
  }
  return dpr;
}

// The road chart depends on the road, the machine's wheelbase and the time base of the shown
// runs only, not on the controllers: an ARC or PRC slider leaves it as drawn.
let roadDrawn = "";

function drawCharts() {
  const modes = shownModes().join(",");
  for (const kind of CHARTS) {
    const c = $("chart-" + kind);
    const dpr = sizeCanvas(c);
    if (kind === "road") {
      const anyRun = shownModes().some((m) => last?.results[m]?.metrics);
      const key = JSON.stringify([shownRoadInputs, anyRun, cursor, dpr, c.width, c.height]);
      if (key === roadDrawn) continue;
      roadDrawn = key;
    }
    try {
      session.draw(c.id, kind, modes, cursor, dpr);
    } catch (e) {
      roadDrawn = "";
      showError(e);
    }
  }
}

function cursorFromEvent(ev) {
  const c = ev.currentTarget;
  const r = c.getBoundingClientRect();
  const left = 70, right = 10; // plot area inset (CSS px): margin + y-label area
  const f = (ev.clientX - r.left - left) / (r.width - left - right);
  const T = scenario.sim.duration;
  return Math.min(T, Math.max(0, f * T));
}

// ---- demo: animated side view ------------------------------------------------------------
let playing = false;
let playStart = 0;
let playFrom = 0;
const cache = {};

function seriesOf(mode) {
  if (!cache[mode] || cache[mode].key !== last) {
    const g = (n) => session.series(mode, n);
    cache[mode] = { key: last, t: g("t"), pitch: g("pitch"), heave: g("heave"), boom: g("boom_angle"), front: g("road_front"), rear: g("road_rear") };
  }
  return cache[mode];
}

function sample(arr, t, dt) {
  if (!arr.length) return 0;
  const x = t / dt;
  const i = Math.max(0, Math.min(arr.length - 2, Math.floor(x)));
  const f = Math.min(1, Math.max(0, x - i));
  return arr[i] * (1 - f) + arr[i + 1] * f;
}

function drawMachine(ctx, s, t, ox, scale, color, alpha, exaggerate) {
  const v = scenario.vehicle;
  const dt = scenario.sim.output_dt;
  const pitch = (sample(s.pitch, t, dt) * exaggerate * Math.PI) / 180;
  const heave = sample(s.heave, t, dt) * exaggerate;
  const boom0 = s.boom[0] ?? 0;
  const dBoom = ((sample(s.boom, t, dt) - boom0) * exaggerate * Math.PI) / 180;
  const H = v.chassis_cog, D = v.boom_pivot;
  const rot = (p, c, a) => {
    const dx = p[0] - c[0], dy = p[1] - c[1];
    return [c[0] + Math.cos(a) * dx - Math.sin(a) * dy, c[1] + Math.sin(a) * dx + Math.cos(a) * dy];
  };
  const chassis = (p) => { const q = rot(p, H, pitch); return [q[0], q[1] + heave]; };
  const Dw = chassis(D);
  const impl = (p) => { const q = rot(p, D, pitch + dBoom); return [q[0] - D[0] + Dw[0], q[1] - D[1] + Dw[1]]; };
  const X = (p) => ox + p[0] * scale;
  const Y = (p) => ctx.canvas.height * 0.78 - p[1] * scale;
  ctx.save();
  ctx.globalAlpha = alpha;
  ctx.lineJoin = "round";
  // Road under this machine: front track sampled ahead and behind.
  const speed = scenario.road.speed;
  ctx.strokeStyle = "#57534e";
  ctx.lineWidth = 3;
  ctx.beginPath();
  for (let x = -2.5; x <= 7.5; x += 0.05) {
    const tt = t + (x - v.front_axle[0]) / speed;
    const h = tt < 0 ? 0 : sample(s.front, tt, dt) * exaggerate;
    const p = [x, h];
    if (x === -2.5) ctx.moveTo(X(p), Y(p)); else ctx.lineTo(X(p), Y(p));
  }
  ctx.stroke();
  // Chassis body (rear frame + cab).
  const body = [[-0.4, 0.9], [3.3, 0.9], [3.3, 1.6], [2.2, 1.7], [2.0, 3.0], [0.9, 3.0], [0.7, 1.9], [-0.4, 1.9]].map(chassis);
  ctx.fillStyle = color;
  ctx.beginPath();
  body.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
  ctx.closePath();
  ctx.fill();
  // Cab window.
  const win = [[1.05, 2.25], [1.9, 2.25], [1.95, 2.85], [1.0, 2.85]].map(chassis);
  ctx.fillStyle = "#e0f2fe";
  ctx.beginPath();
  win.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
  ctx.closePath();
  ctx.fill();
  // Boom, bucket and the lift cylinder.
  const E = impl(v.cylinder_boom_pin), C = chassis(v.cylinder_chassis_pin);
  const pl = scenario.payload.position;
  const tip = impl([pl[0] - 0.2, pl[1] + 0.1]);
  ctx.strokeStyle = color;
  ctx.lineWidth = 0.22 * scale;
  ctx.lineCap = "round";
  ctx.beginPath();
  ctx.moveTo(X(Dw), Y(Dw));
  ctx.lineTo(X(tip), Y(tip));
  ctx.stroke();
  ctx.strokeStyle = "#cbd5e1";
  ctx.lineWidth = 0.1 * scale;
  ctx.beginPath();
  ctx.moveTo(X(C), Y(C));
  ctx.lineTo(X(E), Y(E));
  ctx.stroke();
  const bucket = [[4.4, 1.5], [5.35, 1.2], [5.45, 0.55], [4.6, 0.5], [4.35, 0.8]].map(impl);
  ctx.fillStyle = "#334155";
  ctx.beginPath();
  bucket.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
  ctx.closePath();
  ctx.fill();
  if (scenario.payload.mass > 0) {
    const heap = [[4.55, 1.2], [5.2, 1.15], [4.95, 1.55]].map(impl);
    ctx.fillStyle = "#a16207";
    ctx.beginPath();
    heap.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
    ctx.fill();
  }
  // Wheels.
  for (const a of [v.front_axle, v.rear_axle]) {
    const c = chassis(a);
    ctx.fillStyle = "#111827";
    ctx.beginPath();
    ctx.arc(X(c), Y(c), scenario.tires.free_radius * scale, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillStyle = "#9ca3af";
    ctx.beginPath();
    ctx.arc(X(c), Y(c), 0.32 * scale, 0, 2 * Math.PI);
    ctx.fill();
  }
  ctx.restore();
}

function drawDemo() {
  const c = $("demo");
  const dpr = sizeCanvas(c);
  const ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  if (!last) return;
  const t = Number($("scrub").value);
  const ex = Number($("exaggerate").value);
  const other = $("demo-mode").value;
  const ghost = $("ghost").checked;
  const panels = ghost ? [[other, 0.5]] : [["none", 0.04], [other, 0.54]];
  const scale = (c.width * (ghost ? 0.75 : 0.42)) / 9.5;
  for (const [mode, x] of panels) {
    const ox = c.width * x + 2.5 * scale;
    if (ghost) drawMachine(ctx, seriesOf("none"), t, ox, scale, COLORS.none, 0.35, ex);
    drawMachine(ctx, seriesOf(mode), t, ox, scale, COLORS[mode], 1, ex);
    const r = last.results[mode];
    ctx.fillStyle = COLORS[mode];
    ctx.font = `${600} ${Math.round(16 * dpr)}px system-ui, sans-serif`;
    ctx.fillText(ghost ? `${NAMES[mode]} (ghost: no control)` : NAMES[mode], c.width * x + 10 * dpr, 26 * dpr);
    if (r.metrics) {
      const red = last.reductions[mode]?.cabin_acc_rms;
      ctx.font = `${Math.round(13 * dpr)}px system-ui, sans-serif`;
      ctx.fillStyle = "#0f172a";
      const extra = red === undefined ? "" : ` (${red > 0 ? "+" : ""}${red.toFixed(1)} %)`;
      ctx.fillText(`cab RMS ${r.metrics.cabin_acc_rms.toFixed(2)} m/s²${extra}`, c.width * x + 10 * dpr, 46 * dpr);
    }
  }
  ctx.fillStyle = "#475569";
  ctx.font = `${Math.round(12 * dpr)}px system-ui, sans-serif`;
  ctx.fillText(`motions ×${ex}`, c.width - 90 * dpr, c.height - 12 * dpr);
  $("clock").textContent = `${t.toFixed(2)} s`;
}

function tick(now) {
  if (!playing) return;
  const T = scenario.sim.duration;
  let t = playFrom + ((now - playStart) / 1000) * Number($("speed").value);
  if (t >= T) {
    t = T;
    playing = false;
    $("play").textContent = "▶ Play";
  }
  $("scrub").value = t;
  cursor = t;
  drawDemo();
  if (playing) requestAnimationFrame(tick);
}

// ---- share, export ------------------------------------------------------------------------
// The address bar holds the share link. It is rewritten once a drag pauses (browsers
// throttle frequent history updates, and encoding the scenario costs every frame).
let shareTimer = 0;
function updateShareLink() {
  clearTimeout(shareTimer);
  shareTimer = setTimeout(() => history.replaceState(null, "", "#" + shareState()), 150);
}

function shareState() {
  return "s=" + btoa(unescape(encodeURIComponent(JSON.stringify({ preset: preset.name, scenario }))))
    .replaceAll("+", "-").replaceAll("/", "_").replaceAll("=", "");
}
function readShare() {
  const m = location.hash.match(/s=([A-Za-z0-9_-]+)/);
  if (!m) return null;
  try {
    const b64 = m[1].replaceAll("-", "+").replaceAll("_", "/");
    return JSON.parse(decodeURIComponent(escape(atob(b64 + "===".slice((b64.length + 3) % 4)))));
  } catch (_) {
    setStatus("The link's settings could not be read; showing the defaults.", true);
    return null;
  }
}
function download(name, blob) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}


// ---- server: saved scenarios ------------------------------------------------------------
let opened = null; // {id, revision, name}

async function api(method, path, body) {
  let resp;
  try {
    resp = await fetch("/api" + path, {
      method,
      headers: body ? { "content-type": "application/json" } : {},
      body: body ? JSON.stringify(body) : undefined,
    });
  } catch (_) {
    throw new Error("Server unreachable: saving, opening and sweeps need `ridelab serve` (cargo xtask serve).");
  }
  const text = await resp.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (_) { data = text; }
  if (!resp.ok) {
    const detail = data?.errors?.length ? data.errors.map((e) => `${e.path} ${e.rule}`).join("; ") : data?.detail ?? resp.statusText;
    throw new Error(`${resp.status}: ${detail}`);
  }
  return data;
}

async function refreshSaved(selectId) {
  try {
    const page = await api("GET", "/scenarios?limit=500");
    const sel = $("saved");
    sel.replaceChildren(new Option("–", ""));
    for (const it of page.items) sel.append(new Option(`${it.name} (rev ${it.revision})`, it.id));
    if (selectId) sel.value = String(selectId);
  } catch (e) {
    $("saved-info").textContent = e.message;
  }
}

async function openSaved(id, revision) {
  const newest = await api("GET", `/scenarios/${id}`);
  const rev = revision ? await api("GET", `/scenarios/${id}/revisions/${revision}`) : newest;
  // The newest 100 revisions (the list is paged, oldest first).
  const list = await api("GET", `/scenarios/${id}/revisions?after=${Math.max(0, newest.revision - 100)}&limit=100`);
  const sel = $("revisions");
  sel.replaceChildren(new Option("latest", ""));
  for (const r of list.items) sel.append(new Option(`rev ${r.revision} · ${r.created_at.slice(0, 19).replace("T", " ")}`, r.revision));
  sel.value = revision ? String(revision) : "";
  const latest = newest.revision;
  opened = { id, revision: latest, name: rev.name };
  $("save-name").value = rev.name;
  $("save-rev").disabled = false;
  $("saved-info").textContent = `Opened “${rev.name}” revision ${rev.revision} (model ${rev.model_version}).`;
  // The stored scenario becomes what "reset" returns to.
  preset = { name: preset.name, description: `Saved scenario “${rev.name}”`, scenario: rev.scenario };
  $("preset-description").textContent = preset.description;
  scenario = clone(rev.scenario);
  $("scrub").max = scenario.sim.duration;
  syncControls();
  schedule();
}

// ---- design view: root locus ------------------------------------------------------------
function drawLocusView() {
  const c = $("locus");
  const dpr = sizeCanvas(c);
  try {
    const info = JSON.parse(session.drawLocus(c.id, dpr));
    $("locus-info").textContent = "Best damping of the pressure loop (linear design, valve included): " +
      info.map((b) => `τ = ${b.tau.toPrecision(3)} s → K_f = ${b.best_gain.toExponential(2)} V·s/Pa, ζ = ${b.best_damping.toFixed(2)}`).join(" · ");
  } catch (e) {
    showError(e);
  }
}

// ---- design view: sweeps ----------------------------------------------------------------
let sweepResult = null;

function fillSweepControls() {
  const defs = [...ARC_SLIDERS, ...SCENARIO_SLIDERS.filter((d) => !d.when)];
  for (const id of ["sw-p1", "sw-p2"]) {
    const sel = $(id);
    for (const d of defs) sel.append(new Option(`${d.label} (${d.path})`, d.path));
  }
  $("sw-p1").value = "arc.filter_gain";
  $("sw-p2").value = "";
  for (const [key, title] of METRICS) $("sw-metric").append(new Option(title, key));
  const setRange = (p, a, b) => {
    const path = $(p).value;
    if (!path) return;
    const v = get(scenario, path);
    $(a).value = Number((v * 0.3).toPrecision(3));
    $(b).value = Number((v * 3).toPrecision(3));
  };
  $("sw-p1").addEventListener("change", () => setRange("sw-p1", "sw-a1", "sw-b1"));
  $("sw-p2").addEventListener("change", () => setRange("sw-p2", "sw-a2", "sw-b2"));
  setRange("sw-p1", "sw-a1", "sw-b1");
}

function sweepAxis(p, a, b, n) {
  const path = $(p).value;
  const start = Number($(a).value), stop = Number($(b).value), steps = Number($(n).value);
  const log = path === "arc.filter_gain" || path === "arc.filter_tau";
  return { path, range: { start, stop, steps, log } };
}

async function runSweep() {
  const axes = [sweepAxis("sw-p1", "sw-a1", "sw-b1", "sw-n1")];
  if ($("sw-p2").value) axes.push(sweepAxis("sw-p2", "sw-a2", "sw-b2", "sw-n2"));
  $("sw-run").disabled = true;
  $("sw-info").textContent = "starting…";
  try {
    const started = await api("POST", "/batches", { scenario, sweep: axes, modes: ["none", "arc", "prc"] });
    const id = started.id;
    await new Promise((resolve) => {
      const es = new EventSource(`/api/batches/${id}/events`);
      const update = (ev) => {
        const p = JSON.parse(ev.data);
        $("sw-progress").value = p.done / p.total;
        $("sw-info").textContent = `${p.done} / ${p.total} runs`;
        if (ev.type === "end") { es.close(); resolve(); }
      };
      es.addEventListener("progress", update);
      es.addEventListener("end", update);
      es.onerror = () => { es.close(); resolve(); };
    });
    const b = await api("GET", `/batches/${id}`);
    if (b.status !== "done") throw new Error(`batch ${b.status}`);
    sweepResult = { axes, batch: b };
    drawSweepView();
    $("sw-info").textContent = `batch ${id}: ${b.total} runs done`;
  } catch (e) {
    $("sw-info").textContent = e.message;
    setStatus(e.message, true);
  } finally {
    $("sw-run").disabled = false;
  }
}

function axisValues(axis) {
  const { start, stop, steps, log } = axis.range;
  return Array.from({ length: steps }, (_, k) => {
    const f = k / (steps - 1);
    if (k === 0) return start;
    if (k === steps - 1) return stop;
    return log ? Math.exp(Math.log(start) + f * Math.log(stop / start)) : start + f * (stop - start);
  });
}

function drawSweepView() {
  if (!sweepResult) return;
  const { axes, batch } = sweepResult;
  const metric = $("sw-metric").value;
  const [, mTitle, unit, scale] = METRICS.find((m) => m[0] === metric);
  const xs = axisValues(axes[0]);
  const ys = axes[1] ? axisValues(axes[1]) : [];
  const value = (variant, mode) => {
    const row = batch.rows.find((r) => r.variant === variant && r.mode === mode);
    return row?.metrics ? row.metrics[metric] * scale : NaN;
  };
  let data;
  if (!ys.length) {
    data = MODES.map((m) => ({ label: NAMES[m], mode: m, values: xs.map((_, i) => value(i, m)) }));
  } else {
    const mode = $("sw-mode").value;
    const vals = [];
    // Variant index = ix * ny + iy (the first axis varies slowest).
    for (let iy = 0; iy < ys.length; iy++) for (let ix = 0; ix < xs.length; ix++) vals.push(value(ix * ys.length + iy, mode));
    data = [{ label: NAMES[mode], mode, values: vals }];
  }
  const c = $("sweep");
  const dpr = sizeCanvas(c);
  const spec = {
    title: ys.length ? `${mTitle} (${unit}), ${NAMES[$("sw-mode").value]}: blue low, amber high` : `${mTitle} (${unit})`,
    x_label: axes[0].path, y_label: ys.length ? axes[1].path : `${mTitle} (${unit})`,
    xs, ys, data, log_x: !ys.length && axes[0].range.log,
  };
  try { drawSweep(c.id, JSON.stringify(spec), dpr); } catch (e) { showError(e); }
}

function pickSweep(ev) {
  if (!sweepResult) return;
  const { axes } = sweepResult;
  const c = ev.currentTarget;
  const r = c.getBoundingClientRect();
  const left = 70, right = 30, top = 30, bottom = 42;
  const fx = (ev.clientX - r.left - left) / (r.width - left - right);
  const fy = 1 - (ev.clientY - r.top - top) / (r.height - top - bottom);
  const xs = axisValues(axes[0]);
  const ys = axes[1] ? axisValues(axes[1]) : [];
  let ix;
  if (ys.length) ix = Math.floor(fx * xs.length);
  else ix = Math.round(fx * (xs.length - 1));
  ix = Math.min(xs.length - 1, Math.max(0, ix));
  set(scenario, axes[0].path, xs[ix]);
  let text = `${axes[0].path} = ${xs[ix].toPrecision(4)}`;
  if (ys.length) {
    const iy = Math.min(ys.length - 1, Math.max(0, Math.floor(fy * ys.length)));
    set(scenario, axes[1].path, ys[iy]);
    text += `, ${axes[1].path} = ${ys[iy].toPrecision(4)}`;
  }
  syncControls();
  schedule();
  setStatus(`Loaded the variant ${text} into the live view.`);
}

// ---- start ------------------------------------------------------------------------------
// ---- a measured run: overlay and fit ----------------------------------------------------------
let measuredName = "";

// The fit of each shown mode to the measured run: RMS error, normalised RMS error,
// correlation and peak timing per signal.
const SIGNAL_UNITS = { cabin_acc: ["m/s²", 1], p_a: ["bar", 1e-5], p_b: ["bar", 1e-5], boom_angle: ["°", 1] };
function renderMeasured() {
  const box = $("measured-info");
  if (!measuredName) {
    box.replaceChildren();
    return;
  }
  const fit = JSON.parse(session.measuredFit(shownModes().join(",")));
  let rows = "";
  for (const m of shownModes()) {
    for (const f of fit[m] ?? []) {
      const [unit, scale] = SIGNAL_UNITS[f.signal];
      rows += `<tr><td><span class="m ${m}">${NAMES[m]}</span> ${f.signal}</td><td>${fmt(f.rms_error * scale, 3)} ${unit}</td>` +
        `<td>${f.normalized_rms_error == null ? "–" : (100 * f.normalized_rms_error).toFixed(0) + " %"}</td>` +
        `<td>${f.correlation == null ? "–" : f.correlation.toFixed(3)}</td>` +
        `<td>${f.peak_time_error == null ? "–" : (f.peak_time_error >= 0 ? "+" : "") + f.peak_time_error.toFixed(3) + " s"}</td></tr>`;
    }
  }
  // The file name is the user's text: set as text, never as markup.
  box.innerHTML = `<strong></strong>` +
    `<table class="fit"><thead><tr><th>simulated vs measured</th><th>RMS error</th><th title="RMS error over the measurement's spread">NRMSE</th><th>corr.</th><th title="time of the largest deviation, simulated minus measured">peak Δt</th></tr></thead><tbody>${rows}</tbody></table>`;
  box.querySelector("strong").textContent = measuredName;
}

async function importMeasured(file) {
  try {
    const info = JSON.parse(session.setMeasured(await file.text()));
    measuredName = `${file.name}: ${info.samples} samples over ${info.duration.toFixed(2)} s (${info.signals.join(", ")})`;
    $("measured-clear").disabled = false;
    // The CSV's speed and road columns, if any, define the run.
    scenario = info.scenario;
    syncControls();
    schedule();
  } catch (e) {
    showError(e);
  }
}

function clearMeasured() {
  session.clearMeasured();
  measuredName = "";
  $("measured-clear").disabled = true;
  $("measured-file").value = "";
  renderMeasured();
  drawCharts();
}

function choosePreset(name, scenarioOverride) {
  preset = presets.find((p) => p.name === name) ?? presets[0];
  $("preset").value = preset.name;
  $("preset-description").textContent = preset.description;
  scenario = clone(scenarioOverride ?? preset.scenario);
  $("scrub").max = scenario.sim.duration;
  syncControls();
  schedule();
}

async function main() {
  try {
    await init();
  } catch (e) {
    setStatus("Could not load the simulation model (web/pkg missing: start with `cargo xtask serve`).", true);
    return;
  }
  loadModes();
  loadMetrics();
  loadTunables();
  session = new Session();
  // `?inline` keeps every run on the page (for comparison); otherwise long runs use a worker.
  if (!new URLSearchParams(location.search).has("inline")) {
    try {
      workerRunner((r) => { worker = r; });
    } catch (_) { /* no module workers here: every run on the page */ }
  }
  $("model-version").textContent = modelVersion();
  presets = JSON.parse(presetsJson());
  for (const p of presets) {
    const o = document.createElement("option");
    o.value = p.name;
    o.textContent = p.name;
    $("preset").append(o);
  }
  buildSliders($("scenario-sliders"), SCENARIO_SLIDERS);
  buildSliders($("arc-sliders"), ARC_SLIDERS);
  $("preset").addEventListener("change", () => choosePreset($("preset").value));
  $("measured-file").addEventListener("change", (ev) => { if (ev.target.files[0]) importMeasured(ev.target.files[0]); });
  $("measured-clear").addEventListener("click", clearMeasured);
  $("filter-kind").addEventListener("change", () => { scenario.arc.filter = $("filter-kind").value; schedule(); });
  $("road-class").addEventListener("change", () => { scenario.road.front.class = $("road-class").value; schedule(); });
  $("pd-enabled").addEventListener("change", () => { scenario.arc.pd_enabled = $("pd-enabled").checked; schedule(); });
  for (const m of MODES) $("show-" + m).addEventListener("change", () => { renderCards(); drawCharts(); });
  $("reset-all").addEventListener("click", () => choosePreset(preset.name));
  $("share").addEventListener("click", async () => {
    const url = location.origin + location.pathname + "#" + shareState();
    try { await navigator.clipboard.writeText(url); setStatus("Share link copied to the clipboard."); }
    catch (_) { setStatus("Share link: " + url); }
  });
  $("export-csv").addEventListener("click", () => download(`ridelab-${preset.name}.csv`, new Blob([session.csv()], { type: "text/csv" })));
  document.querySelectorAll("button.png").forEach((b) => b.addEventListener("click", () => {
    $(b.dataset.canvas).toBlob((blob) => download(`${b.dataset.canvas}.png`, blob));
  }));
  for (const kind of CHARTS) {
    const c = $("chart-" + kind);
    c.addEventListener("mousemove", (ev) => { cursor = cursorFromEvent(ev); $("scrub").value = cursor; drawCharts(); });
    c.addEventListener("mouseleave", () => { if (!playing) { cursor = NaN; drawCharts(); } });
  }
  const view = (name) => {
    for (const v of ["tune", "demo", "design"]) {
      $(`${v}-view`).hidden = v !== name;
      $(`tab-${v}`).classList.toggle("active", v === name);
      $(`tab-${v}`).setAttribute("aria-pressed", v === name);
    }
    if (name === "demo") drawDemo();
    else if (name === "design") { drawLocusView(); drawSweepView(); }
    else drawCharts();
  };
  $("tab-tune").addEventListener("click", () => view("tune"));
  $("tab-demo").addEventListener("click", () => view("demo"));
  $("tab-design").addEventListener("click", () => view("design"));
  fillSweepControls();
  $("sw-run").addEventListener("click", runSweep);
  $("sw-metric").addEventListener("change", drawSweepView);
  $("sw-mode").addEventListener("change", drawSweepView);
  $("sweep").addEventListener("click", pickSweep);
  $("save-new").addEventListener("click", async () => {
    const name = $("save-name").value.trim() || `${preset.name} tuning`;
    try {
      const s = await api("POST", "/scenarios", { name, description: `from preset ${preset.name}`, scenario });
      await refreshSaved(s.id);
      await openSaved(s.id);
      setStatus(`Saved “${name}” as scenario ${s.id}, revision 1.`);
    } catch (e) { setStatus(e.message, true); }
  });
  $("save-rev").addEventListener("click", async () => {
    if (!opened) return;
    try {
      const s = await api("PUT", `/scenarios/${opened.id}`, { revision: opened.revision, name: $("save-name").value.trim() || opened.name, scenario });
      await refreshSaved(s.id);
      await openSaved(s.id);
      setStatus(`Saved revision ${s.revision} of “${s.name}”.`);
    } catch (e) { setStatus(e.message, true); }
  });
  $("saved").addEventListener("change", async () => {
    const id = $("saved").value;
    if (!id) return;
    try { await openSaved(Number(id)); } catch (e) { setStatus(e.message, true); }
  });
  $("revisions").addEventListener("change", async () => {
    if (!opened) return;
    const r = $("revisions").value;
    try { await openSaved(opened.id, r ? Number(r) : undefined); } catch (e) { setStatus(e.message, true); }
  });
  refreshSaved();
  $("present").addEventListener("click", async () => {
    document.body.classList.toggle("present");
    try { if (!document.fullscreenElement) await document.documentElement.requestFullscreen(); else await document.exitFullscreen(); } catch (_) { /* not allowed */ }
    drawCharts();
    drawDemo();
  });
  $("play").addEventListener("click", () => {
    playing = !playing;
    $("play").textContent = playing ? "❚❚ Pause" : "▶ Play";
    if (playing) {
      if (Number($("scrub").value) >= scenario.sim.duration) $("scrub").value = 0;
      playFrom = Number($("scrub").value);
      playStart = performance.now();
      requestAnimationFrame(tick);
    }
  });
  for (const id of ["scrub", "exaggerate", "demo-mode", "ghost"]) $(id).addEventListener("input", () => { cursor = Number($("scrub").value); drawDemo(); });
  window.addEventListener("resize", () => { drawCharts(); drawDemo(); if (!$("design-view").hidden) { drawLocusView(); drawSweepView(); } });
  const shared = readShare();
  choosePreset(shared?.preset ?? "case1", shared?.scenario);
  $("sw-p1").dispatchEvent(new Event("change"));
  const wanted = new URLSearchParams(location.search).get("view");
  if (wanted === "demo") {
    $("scrub").value = 1.5;
    view("demo");
  } else if (wanted === "design") {
    view("design");
  }
}

main();
