// Runs kept to compare with: "Pin as baseline" and "Keep" copy the current runs (every shown
// mode) into the core's session, which draws them dashed under the live ones; the cards show
// each mode's change against the baseline. Each kept set lists the settings in which it
// differs from the current ones, can be shown or hidden, renamed or let go; the set exports
// as CSV (every metric) and as JSON (the settings). Undo and redo step through the settings.
import { state, update, subscribe, shownModes } from "./state.js";
import { clone, pct } from "./format.js";
import { fmt } from "./model.js";
import { setStatus } from "./status.js";
import { syncControls } from "./controls.js";
import { download } from "./charts.js";

const $ = (id) => document.getElementById(id);

let keptIds = 0;

// Keep the current runs of the shown modes; `baseline`: as the baseline (the previous one
// stays kept, no longer the baseline).
function keep(baseline) {
  // Numbered by how many were ever kept: names stay unique (legends and readouts tell the
  // sets apart by them).
  const n = keptIds + 1;
  const name = baseline ? `Baseline ${n}` : `Run ${n}`;
  const got = JSON.parse(state.session.keep(name, shownModes().join(",")));
  if (!got) {
    setStatus("Nothing to keep yet: no run has finished.", true);
    return;
  }
  const kept = state.kept.map((k) => (baseline ? { ...k, baseline: false } : k));
  kept.push({ ...got, id: ++keptIds, shown: true, baseline: baseline || !state.kept.some((k) => k.baseline) });
  update({ kept });
  setStatus(`Kept the current runs as “${name}”${kept.at(-1).baseline ? ", the baseline" : ""}.`);
}

// Every leaf of a scenario by its dotted path.
function leaves(obj, prefix = "", out = new Map()) {
  for (const [k, v] of Object.entries(obj ?? {})) {
    const path = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v)) leaves(v, path, out);
    else out.set(path, v);
  }
  return out;
}

// The settings in which `scenario` differs from the current one, as "label old → new".
export function differences(scenario) {
  const defs = new Map([...state.tables.sliders.scenario, ...state.tables.sliders.arc].map((d) => [d.path, d]));
  const now = leaves(state.scenario);
  const out = [];
  for (const [path, v] of leaves(scenario)) {
    const cur = now.get(path);
    if (JSON.stringify(cur) === JSON.stringify(v)) continue;
    const d = defs.get(path);
    const show = (x) => (typeof x === "number" ? fmt(x * (d?.scale ?? 1), d?.digits ?? 3) : JSON.stringify(x));
    out.push(`${d ? d.label : path} ${show(v)} → ${show(cur)}${d ? " " + d.unit : ""}`);
  }
  return out;
}

export function renderKept() {
  const list = $("kept-list");
  // The list is rebuilt: the control that had the focus gets it back.
  const had = list.contains(document.activeElement) ? document.activeElement : null;
  const focusKey = had ? [had.closest(".kept-item")?.dataset.id, had.className, had.type].join("|") : null;
  list.replaceChildren();
  $("kept-empty").hidden = state.kept.length > 0;
  $("kept-csv").disabled = $("kept-json").disabled = state.kept.length === 0;
  state.kept.forEach((k, i) => {
    const li = document.createElement("li");
    li.className = "kept-item" + (k.baseline ? " baseline" : "");
    const diff = differences(k.scenario);
    li.dataset.id = String(k.id);
    li.innerHTML = `<label class="check"><input type="checkbox" ${k.shown ? "checked" : ""}></label>
      <input class="name" type="text" value="" maxlength="40" aria-label="Name of kept run ${i + 1}">
      ${k.baseline ? '<span class="tag">baseline</span>' : '<button class="make-base" type="button">Make baseline</button>'}
      <span class="diff"></span>
      <button class="drop" type="button">✕</button>`;
    // (Names are the user's text: set as text, never as markup.)
    li.querySelector("input.name").value = k.name;
    li.querySelector("input[type=checkbox]").setAttribute("aria-label", `Show ${k.name}`);
    li.querySelector(".drop").setAttribute("aria-label", `Let ${k.name} go`);
    li.querySelector(".diff").textContent = diffText(diff);
    li.querySelector(".diff").title = diff.join("\n");
    // (By the set's id, not its place: a list re-rendered since leaves no stale index.)
    const at = () => state.kept.findIndex((x) => x.id === k.id);
    const change = (f) => {
      const j = at();
      if (j >= 0) update({ kept: f(j) });
    };
    li.querySelector("input[type=checkbox]").addEventListener("change", (ev) => {
      change((j) => {
        state.session.showKept(j, ev.target.checked);
        return state.kept.map((x, n) => (n === j ? { ...x, shown: ev.target.checked } : x));
      });
    });
    li.querySelector("input.name").addEventListener("change", (ev) => {
      const name = ev.target.value.trim() || k.name;
      change((j) => {
        state.session.renameKept(j, name);
        return state.kept.map((x, n) => (n === j ? { ...x, name } : x));
      });
    });
    li.querySelector(".make-base")?.addEventListener("click", () => change((j) => state.kept.map((x, n) => ({ ...x, baseline: n === j }))));
    li.querySelector(".drop").addEventListener("click", () => {
      change((j) => {
        state.session.dropKept(j);
        return state.kept.filter((_, n) => n !== j);
      });
    });
    list.append(li);
  });
  if (focusKey) {
    const again = [...list.querySelectorAll("input, button")].find((el) => [el.closest(".kept-item")?.dataset.id, el.className, el.type].join("|") === focusKey);
    (again ?? $("keep-run")).focus();
  }
}

// Each kept set's differences from the current settings, where they changed.
function updateDiffs() {
  for (const li of $("kept-list").querySelectorAll(".kept-item")) {
    const k = state.kept.find((x) => String(x.id) === li.dataset.id);
    if (!k) continue;
    const el = li.querySelector(".diff");
    const text = diffText(differences(k.scenario));
    if (el.textContent !== text) el.textContent = text;
  }
}

const diffText = (diff) => (diff.length ? `differs: ${diff.slice(0, 4).join(" · ")}${diff.length > 4 ? ` · +${diff.length - 4} more` : ""}` : "same settings as now");

// ---- undo and redo of the settings --------------------------------------------------------
// A snapshot of the scenario once a change has settled (a drag is one step), up to 100.
const past = [];
const future = [];
let settled = null;
let timer = 0;
let restoring = false;

function record() {
  const now = JSON.stringify(state.scenario);
  if (now === settled) return;
  if (settled !== null) {
    past.push(settled);
    if (past.length > 100) past.shift();
    future.length = 0;
  }
  settled = now;
  syncUndo();
}

function step(from, to) {
  clearTimeout(timer);
  record();
  if (!from.length) return;
  to.push(settled);
  settled = from.pop();
  restoring = true;
  update({ scenario: JSON.parse(settled) });
  restoring = false;
  syncControls();
  syncUndo();
}
export const undo = () => step(past, future);
export const redo = () => step(future, past);

function syncUndo() {
  $("undo").disabled = past.length === 0;
  $("redo").disabled = future.length === 0;
}

export function wireKept() {
  state.kept = [];
  $("keep-baseline").addEventListener("click", () => keep(true));
  $("keep-run").addEventListener("click", () => keep(false));
  $("kept-csv").addEventListener("click", () => download("ridelab-kept-runs.csv", new Blob([state.session.keptCsv()], { type: "text/csv" })));
  $("kept-json").addEventListener("click", () => {
    const sets = JSON.parse(state.session.keptJson()).map((k, i) => ({ ...k, shown: state.kept[i]?.shown, baseline: state.kept[i]?.baseline }));
    const doc = { current: { scenario: clone(state.scenario) }, kept: sets, model_version: state.last?.model_version };
    download("ridelab-kept-runs.json", new Blob([JSON.stringify(doc, null, 2)], { type: "application/json" }));
  });
  $("undo").addEventListener("click", undo);
  $("redo").addEventListener("click", redo);
  window.addEventListener("keydown", (ev) => {
    const typing = ["INPUT", "SELECT", "TEXTAREA"].includes(document.activeElement?.tagName) && document.activeElement.type !== "range";
    if (!(ev.ctrlKey || ev.metaKey) || typing || state.present) return;
    const k = ev.key.toLowerCase();
    if (k === "z" && !ev.shiftKey) undo();
    else if ((k === "z" && ev.shiftKey) || k === "y") redo();
    else return;
    ev.preventDefault();
  });
  subscribe((ch) => {
    // Another preset or saved scenario is a new start: undo does not go back across it (its
    // steps would restore settings without the preset or scenario they were made on).
    if ("preset" in ch && !restoring) {
      clearTimeout(timer);
      past.length = future.length = 0;
      settled = JSON.stringify(state.scenario);
      syncUndo();
      return renderKept();
    }
    if ("scenario" in ch && !restoring) {
      clearTimeout(timer);
      timer = setTimeout(record, 400);
      if (settled === null) record();
    }
    // (A slider step changes the settings only: the kept sets' differences are rewritten,
    // not the list; with none kept, nothing is touched, so a drag leaves the page's styles
    // clean for the charts' next draw.)
    if ("kept" in ch) renderKept();
    else if ("scenario" in ch && state.kept.length) updateDiffs();
  });
  renderKept();
  syncUndo();
}

// A mode's change in a metric against the baseline: a percentage for a relative metric
// (null over a baseline that reads as zero), else the signed difference.
export function againstBaseline(key, m, scale, relative) {
  const base = state.kept.find((k) => k.baseline && k.shown)?.metrics?.[m]?.[key];
  const cur = state.last?.results[m]?.metrics?.[key];
  if (base === undefined || cur === undefined) return null;
  const d = cur - base;
  if (relative) {
    const p = (100 * d) / Math.abs(base);
    const text = pct(p, base * scale, 1e-3);
    return text === null ? null : { text, sign: Math.sign(p) };
  }
  return { text: `${d > 0 ? "+" : d < 0 ? "−" : "±"}${fmt(Math.abs(d * scale), 3)}`, sign: 0 };
}

