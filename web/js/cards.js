// The metric cards (every shown mode's value and its change against no control), the
// lift-off and instability warnings, and the headline the presentation leads with.
import { state, shownModes } from "./state.js";
import { fmt, pct } from "./format.js";
import { flagSlider } from "./controls.js";

const $ = (id) => document.getElementById(id);

// A change is shown only against a baseline that reads as more than zero on its card.
const change = (key, m, scale) => {
  const base = state.last.results.none?.metrics?.[key];
  return pct(state.last.reductions[m]?.[key], base === undefined ? undefined : base * scale, 1e-3);
};

export function renderCards() {
  if (!state.last) return;
  renderLiftOff();
  renderWarnings();
  const { names } = state.tables;
  const box = $("cards");
  box.replaceChildren();
  for (const { name: key, label, unit, scale, help } of state.tables.metrics) {
    const card = document.createElement("div");
    card.className = "card";
    card.title = help;
    card.dataset.metric = key;
    let rows = "";
    for (const m of shownModes()) {
      const r = state.last.results[m];
      const v = r.metrics ? r.metrics[key] * scale : NaN;
      const red = state.last.reductions[m]?.[key];
      const text = key.startsWith("boom") ? null : change(key, m, scale);
      const cls = text === null || red === undefined ? "" : red < 0 ? "better" : "worse";
      const warn = state.last.warnings?.[m]?.length ? ` <span class="warn" title="${state.last.warnings[m].map((w) => w.message).join("; ")}">⚠</span>` : "";
      rows += `<span class="m ${m}">${names[m]}${warn}</span><span class="v" data-mode="${m}">${fmt(v, 3)}</span>` +
        `<span class="r ${cls}">${text ?? (m === "none" || key.startsWith("boom") ? "" : "–")}</span>`;
    }
    card.innerHTML = `<h3>${label} <span class="unit">(${unit})</span></h3><div class="vals">${rows}</div>`;
    box.append(card);
  }
}

// Wheels off the ground: a regime the thesis's bilateral tires could not enter, where the
// reductions swing with bump height and speed. Named with each shown mode's airborne times.
function renderLiftOff() {
  const parts = [];
  for (const m of shownModes()) {
    const x = state.last.results[m]?.metrics;
    if (x && (x.airborne_time_front > 0 || x.airborne_time_rear > 0)) {
      parts.push(`${state.tables.names[m]}: front ${x.airborne_time_front.toFixed(2)} s, rear ${x.airborne_time_rear.toFixed(2)} s`);
    }
  }
  const box = $("liftoff");
  box.hidden = parts.length === 0;
  box.textContent = parts.length
    ? `⚠ Wheels leave the ground (airborne time, ${parts.join("; ")}). The thesis's model could not lift off: compare reductions with care.`
    : "";
}

// Instability and drift (the core's diagnose): a banner and a flag on the slider concerned.
function renderWarnings() {
  const lines = [];
  const flagged = {};
  for (const m of shownModes()) {
    for (const w of state.last.warnings?.[m] ?? []) {
      lines.push(`${state.tables.names[m]}: ${w.message}`);
      for (const p of w.paths) flagged[p] = w.kind === "limit_cycle" ? "⚠ past the stability limit: the loop limit-cycles" : "⚠ the boom drifts";
    }
  }
  const box = $("instability");
  box.hidden = lines.length === 0;
  box.textContent = lines.length ? `⚠ ${lines.join(" · ")}` : "";
  for (const def of state.tables.sliders.arc) flagSlider(def.path, flagged[def.path]);
}

// "ARC: −25.7 % cab vibration, −27.7 % load pressure vs no control": one line per controller.
export function headline() {
  const out = [];
  if (!state.last?.results.none?.metrics) return out;
  for (const m of state.tables.modes.filter((x) => x !== "none")) {
    if (!state.last.results[m]?.metrics) continue;
    const cab = change("cabin_acc_rms", m, 1);
    const pl = change("pressure_load_rms", m, 1e-5);
    out.push({ mode: m, cab, pl, warn: (state.last.warnings?.[m] ?? []).map((w) => w.message) });
  }
  return out;
}
