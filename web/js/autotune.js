// The Auto-tune panel (Design view): a tuning on the server (POST /api/tunings, docs/model.md
// §19) over the current scenario, or it at several payloads or speeds; its Pareto front drawn
// live from the job's events, and a click on a point loading that point's gains.
import { state, update } from "./state.js";
import { get, set } from "./format.js";
import { sizeCanvas } from "./charts.js";
import { drawFront, objectivesJson, tuneDefaultsJson, fmt } from "./model.js";
import { api } from "./saved.js";
import { setStatus, showError } from "./status.js";
import { showTip, hideTip, plotFraction } from "./tooltip.js";
import { syncControls } from "./controls.js";

const $ = (id) => document.getElementById(id);
// What the tuner may free (the tunables table's `tune`: ARC's gains, the valve's bandwidth).
const freeable = () => [...state.tables.sliders.arc, ...state.tables.sliders.scenario].filter((d) => d.tune);

let objectives = [];
// The tuning shown: its request's tunables and objectives, the front, the reference, the pick.
let tuning = null;
let drawn = null;
let running = null;

export function wireAutotune() {
  objectives = JSON.parse(objectivesJson());
  // The core's defaults: the objectives, and the gains freed (the pressure filter's).
  const defaults = JSON.parse(tuneDefaultsJson());
  for (const d of freeable()) {
    const id = `at-free-${d.path.replace(/\W/g, "-")}`;
    const box = Object.assign(document.createElement("input"), { type: "checkbox", id, value: d.path, checked: defaults.free.includes(d.path) });
    const label = Object.assign(document.createElement("label"), { htmlFor: id, title: `${d.shownMin}–${d.shownMax} ${d.unit}` });
    label.append(box, ` ${d.label}`);
    $("at-free").append(label);
  }
  for (const o of objectives) {
    const text = `${o.label} (${o.unit === "%" ? "% vs no control" : o.unit})`;
    $("at-x").append(new Option(text, o.name));
    $("at-y").append(new Option(text, o.name));
  }
  [$("at-x").value, $("at-y").value] = defaults.objectives;
  $("at-margin").parentElement.lastChild.textContent = ` keep a ${state.tables.minGainMarginDb} dB gain margin`;
  $("at-run").addEventListener("click", runTuning);
  $("at-cancel").addEventListener("click", () => running && api("POST", `/tunings/${running}/cancel`).catch(showError));
  $("front").addEventListener("click", pickPoint);
  $("front").addEventListener("mousemove", hoverPoint);
  $("front").addEventListener("mouseleave", hideTip);
}

// The request: the current scenario (and its variations), the ticked gains, two objectives.
function request() {
  const free = [...$("at-free").querySelectorAll("input:checked")].map((b) => ({ path: b.value }));
  const x = $("at-x").value, y = $("at-y").value, aggregate = $("at-agg").value;
  // The variations tuned over, from the tunables' table: the payload across its range (empty,
  // half, full), or the speed a slider step of ±2 shown units (km/h) around the current one.
  const { tunableDefs } = state.tables;
  const payload = tunableDefs["payload.mass"], speed = tunableDefs["road.speed"];
  const vary = {
    one: [],
    payload: [{ path: payload.path, values: [0, 0.5, 1].map((f) => (payload.min + f * (payload.max - payload.min)) / payload.scale) }],
    speed: [{ path: speed.path, values: [-2, 0, 2].map((dv) => Math.max(speed.min, get(state.scenario, speed.path) * speed.scale + dv) / speed.scale) }],
  }[$("at-set").value];
  // The population and the scalarisations are the core's defaults for the budget.
  const evals = Number($("at-evals").value);
  return {
    scenarios: [{ scenario: state.scenario, label: state.preset.name }],
    tunables: free,
    objectives: [{ metric: x, aggregate }, { metric: y, aggregate }],
    constraints: { gain_margin: $("at-margin").checked },
    vary,
    max_evaluations: evals,
    seed: Number($("at-seed").value),
  };
}

function problem(text) {
  $("at-info").textContent = text;
  $("at-info").classList.add("error");
}

async function runTuning() {
  const spec = request();
  if (!spec.tunables.length) return problem("Tick at least one gain to free.");
  if (spec.objectives[0].metric === spec.objectives[1].metric) return problem("Choose two different objectives.");
  if (!Number.isInteger(spec.max_evaluations) || spec.max_evaluations < 25 || spec.max_evaluations > 5000) {
    return problem("Evaluations: a whole number from 25 to 5000.");
  }
  $("at-info").classList.remove("error");
  $("at-run").disabled = true;
  $("at-progress").value = 0;
  $("at-info").textContent = "starting…";
  const paths = spec.tunables.map((t) => t.path);
  try {
    const started = await api("POST", "/tunings", spec);
    running = started.id;
    $("at-cancel").disabled = false;
    tuning = { id: running, paths, objectives: spec.objectives.map((o) => o.metric), front: [], reference: null, picked: null };
    drawFrontView();
    await new Promise((resolve) => {
      const es = new EventSource(`/api/tunings/${running}/events`);
      const progress = (ev) => {
        const p = JSON.parse(ev.data);
        const planned = p.planned ?? p.max_evaluations;
        $("at-progress").value = planned ? Math.min(1, p.evaluations / planned) : 1;
        $("at-info").textContent = `${p.evaluations} / ${planned} evaluations, scalarisation ${p.direction} of ${p.directions}, ` +
          `${p.feasible} feasible, ${p.front.length} on the front`;
        tuning.front = p.front;
        drawFrontView();
        if (ev.type === "end") { es.close(); resolve(); }
      };
      es.addEventListener("progress", progress);
      es.addEventListener("end", progress);
      // A dropped stream: the job goes on; its state is polled below.
      es.onerror = () => { es.close(); resolve(); };
    });
    let done = await api("GET", `/tunings/${running}`);
    while (done.status === "queued" || done.status === "running") {
      await new Promise((r) => setTimeout(r, 500));
      done = await api("GET", `/tunings/${running}`);
      const planned = done.progress.planned ?? done.progress.max_evaluations;
      $("at-progress").value = planned ? Math.min(1, done.progress.evaluations / planned) : 1;
    }
    if (done.status !== "done") throw new Error(`tuning ${done.status}${done.error ? `: ${done.error}` : ""}`);
    const r = done.result;
    Object.assign(tuning, { front: r.front, reference: r.reference });
    drawFrontView();
    const best = r.front.length ? r.front.reduce((a, b) => (b.objectives[0] < a.objectives[0] ? b : a)) : null;
    const unit = (k) => objectives.find((o) => o.name === tuning.objectives[k])?.unit ?? "";
    $("at-progress").value = 1;
    // The count made against the count asked: whole generations (or a search that converged).
    const budget = r.evaluations === r.max_evaluations
      ? `${r.evaluations} evaluations`
      : r.evaluations === r.planned
        ? `${r.evaluations} of the ${r.max_evaluations} evaluations asked (the reference, then whole generations of ${r.population} candidates on ${r.directions} scalarisations)`
        : `${r.evaluations} evaluations (of ${r.planned} planned: a search converged and stopped early)`;
    const agree = r.front.length === 1 && r.feasible > 1
      ? " One best point: these objectives do not trade off here (lowering one lowers the other); choose two that conflict, such as a_w against the valve effort, for a front."
      : "";
    $("at-info").textContent = `tuning ${budget}, ${r.feasible} feasible, over ${r.scenarios.length} scenario(s): ` +
      `${r.front.length} ${r.front.length === 1 ? "point" : "points"} on the front` +
      (best ? `; best objective 1: ${fmt(best.objectives[0], 2)} ${unit(0)} against ${fmt(r.reference.objectives[0], 2)} ${unit(0)} now` : "") + "." + agree;
  } catch (e) {
    problem(e.message);
    setStatus(e.message, true);
  } finally {
    running = null;
    $("at-run").disabled = false;
    $("at-cancel").disabled = true;
  }
}

const label = (k) => {
  const o = objectives.find((x) => x.name === tuning.objectives[k]);
  return o ? `${o.label} (${o.unit === "%" ? "% against no control" : o.unit})` : tuning.objectives[k];
};

export function drawFrontView() {
  if (!tuning || state.view !== "design" || state.present) return;
  const c = $("front");
  const dpr = sizeCanvas(c);
  const xy = (p) => [p.objectives[0], p.objectives[1]];
  const spec = {
    title: `Pareto front: ${tuning.front.length} point(s)`,
    x_label: label(0), y_label: label(1),
    points: tuning.front.map(xy),
    reference: tuning.reference && tuning.reference.objectives.every((v) => v != null) ? xy(tuning.reference) : null,
    picked: tuning.picked,
  };
  try {
    drawn = JSON.parse(drawFront(c.id, JSON.stringify(spec), dpr));
  } catch (e) {
    showError(e);
  }
}

// The front point nearest a pointer on the plot (in pixels), its index and distance (device
// px), or null off the plot.
function pointAt(ev) {
  if (!tuning || !drawn || !tuning.front.length) return null;
  const f = plotFraction(ev, drawn);
  if (!f) return null;
  const [left, top, right, bottom] = drawn.plot;
  const at = (p) => [
    left + ((p.objectives[0] - drawn.x_range[0]) / (drawn.x_range[1] - drawn.x_range[0])) * (right - left),
    bottom - ((p.objectives[1] - drawn.y_range[0]) / (drawn.y_range[1] - drawn.y_range[0])) * (bottom - top),
  ];
  const dist = (p) => Math.hypot(at(p)[0] - f.cx, at(p)[1] - f.cy);
  const k = tuning.front.reduce((best, p, i) => (dist(p) < dist(tuning.front[best]) ? i : best), 0);
  return { k, px: dist(tuning.front[k]) / f.kx };
}

// Hovering near a front point: its objectives and gains.
function hoverPoint(ev) {
  const hit = pointAt(ev);
  if (!hit || hit.px > 24) return hideTip();
  const point = tuning.front[hit.k];
  const defs = freeable();
  const lines = [`front point ${hit.k + 1} of ${tuning.front.length} (click to load its gains)`,
    ...point.objectives.map((v, i) => `${label(i)}: ${fmt(v, 3)}`),
    ...tuning.paths.map((path, i) => {
      const d = defs.find((x) => x.path === path);
      return `${d.label} = ${fmt(point.values[i] * d.scale, 3)} ${d.unit}`;
    })];
  showTip(ev, lines);
}

// A click loads the nearest front point (in pixels) into the sliders.
function pickPoint(ev) {
  if (running) return;
  const hit = pointAt(ev);
  // Only clicks on the plot (not its axes, title or margins) pick.
  if (!hit) return;
  const k = hit.k;
  const point = tuning.front[k];
  const defs = freeable();
  const parts = tuning.paths.map((path, i) => {
    set(state.scenario, path, point.values[i]);
    const d = defs.find((x) => x.path === path);
    return `${d.label} = ${(point.values[i] * d.scale).toPrecision(4)} ${d.unit}`;
  });
  tuning.picked = k;
  $("at-picked").textContent = `Loaded front point ${k + 1} (${point.objectives.map((v) => v.toFixed(2)).join(", ")}): ${parts.join(", ")}.`;
  syncControls();
  update({ scenario: state.scenario, redraw: true });
  setStatus(`Loaded the tuned gains of front point ${k + 1} into the sliders.`);
}
