// The metric cards (every shown mode's value and its change against no control), the
// lift-off and instability warnings, and the loop's gain margin in their place when none.
import { state, shownModes } from "./state.js";
import { pct } from "./format.js";
import { fmt } from "./model.js";
import { flagSlider } from "./controls.js";
import { againstBaseline } from "./kept.js";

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
  const baseline = state.kept?.find((k) => k.baseline && k.shown);
  box.classList.toggle("with-baseline", !!baseline);
  for (const { name: key, label, unit, scale, help, relative } of state.tables.metrics) {
    const card = document.createElement("div");
    card.className = "card";
    card.title = help;
    card.dataset.metric = key;
    let rows = "";
    for (const m of shownModes()) {
      const r = state.last.results[m];
      const v = r.metrics ? r.metrics[key] * scale : NaN;
      const red = state.last.reductions[m]?.[key];
      const text = relative ? change(key, m, scale) : null;
      // A run near or past the stability limit is no result: its figures are struck through,
      // never coloured as an improvement.
      const bad = (state.last.warnings?.[m] ?? []).some((w) => w.invalid);
      const cls = bad ? "invalid" : text === null || red === undefined ? "" : red < 0 ? "better" : "worse";
      const warn = state.last.warnings?.[m]?.length ? ` <span class="warn" title="${state.last.warnings[m].map((w) => w.message).join("; ")}">⚠</span>` : "";
      rows += `<span class="m ${m}">${names[m]}${warn}</span><span class="v${bad ? " invalid" : ""}" data-mode="${m}">${fmt(v, 3)}</span>` +
        `<span class="r ${cls}"${bad ? ' title="not a result: the loop is near or past its stability limit"' : ""}>${text ?? (m === "none" || !relative ? "" : "–")}</span>`;
      if (baseline) {
        const b = bad ? null : againstBaseline(key, m, scale, relative);
        const bc = !b || !relative ? "" : b.sign < 0 ? "better" : b.sign > 0 ? "worse" : "";
        const against = baseline.name.replace(/[&<>"']/g, (ch) => `&#${ch.charCodeAt(0)};`);
        rows += `<span class="b ${bc}" data-mode="${m}" title="against ${against}">${b ? "Δ " + b.text : "–"}</span>`;
      }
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
  // (An alert is spoken when its text changes: the same text is not written again.)
  const text = parts.length
    ? `⚠ Wheels leave the ground (airborne time, ${parts.join("; ")}). The thesis's model could not lift off: compare reductions with care.`
    : "";
  if (box.textContent !== text) box.textContent = text;
}

// Instability and drift (the core's diagnose): a banner and a flag on the slider concerned.
function renderWarnings() {
  const lines = [];
  const flagged = {};
  for (const m of shownModes()) {
    for (const w of state.last.warnings?.[m] ?? []) {
      lines.push(`${state.tables.names[m]}: ${w.message}`);
      for (const p of w.paths) flagged[p] = { limit_cycle: "⚠ past the stability limit: the loop limit-cycles", low_gain_margin: `⚠ near the stability limit: gain margin under ${state.tables.minGainMarginDb} dB` }[w.kind] ?? "⚠ the boom drifts";
    }
  }
  const box = $("instability");
  box.hidden = lines.length === 0;
  const text = lines.length ? `⚠ ${lines.join(" · ")}` : "";
  if (box.textContent !== text) box.textContent = text;
  for (const def of state.tables.sliders.arc) flagSlider(def.path, flagged[def.path]);
  // The loop's margin in the banner's reserved place while nothing is flagged.
  const gm = state.last.gain_margin;
  const margin = $("margin");
  margin.hidden = lines.length > 0 || !$("liftoff").hidden || !state.shown.arc;
  margin.title = "The pressure loop's gain margin from the design tools (filter, valve, hydraulics, sample-and-hold): how far the gains may grow before the loop oscillates.";
  margin.textContent = Number.isFinite(gm?.margin_db)
    ? `ARC's pressure loop: gain margin ${gm.margin_db.toFixed(1)} dB (presets keep ≥ ${state.tables.minGainMarginDb} dB; limit K_f = ${gm.critical_gain.toExponential(2)}, ${gm.frequency.toFixed(0)} Hz)`
    : "";
}
