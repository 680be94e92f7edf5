// The model (wasm-core, web/pkg) and the tables every view is built from: modes, metrics and
// tunables come from the core's one table each (modes::MODES, metrics::METRICS,
// tunables::TUNABLES), never from a second copy here.
import init, { presetsJson, modesJson, metricsJson, tunablesJson, comfortJson, comfort, modelVersion, Session, drawSweep, drawRobust, drawFront, objectivesJson, sweepValues, formatNumber, signalsJson, chartsJson, minGainMarginDb, tuneDefaultsJson, choicesJson, checkScenario, seriesJson, sweepGainMargins, plausibilityJson } from "../pkg/ridelab_browser.js";

export { checkScenario, plausibilityJson, sweepGainMargins, Session, drawSweep, drawRobust, drawFront, objectivesJson, tuneDefaultsJson, modelVersion, comfort, sweepValues };

// A number as the page shows it, `digits` after the point (the core's one rule, as the charts'
// ticks): "7.94e-8", "1.235", "–" when not finite.
export const fmt = (v, digits) => formatNumber(v, digits);

let shownTables = null;
// A metric's SI value as people read it: "0.41 m/s²", "38.2 bar".
export const shownMetric = (name, si, digits) => {
  const d = shownTables.metricDefs[name];
  return `${fmt(si * d.display_scale, digits)} ${d.display_unit}`;
};
// A tunable's SI value in the unit its slider shows: "7 km/h".
export const shownTunable = (path, si, digits) => {
  const d = shownTables.tunableDefs[path];
  return `${fmt(si * d.scale, digits ?? d.digits)} ${d.unit}`;
};

// The compiled module, compiled once and handed to the Web Workers (js/runner.js), which then
// share its code, the engine's optimised tiers included, instead of compiling their own.
let compiled = null;
export const compiledModule = () => compiled;

// Load the module and read its tables; throws if web/pkg is missing.
export async function loadModel() {
  const url = new URL("../pkg/ridelab_browser_bg.wasm", import.meta.url);
  // Streaming where the browser has it and the server says application/wasm; else from bytes.
  const bytes = async () => WebAssembly.compile(await (await fetch(url)).arrayBuffer());
  compiled = typeof WebAssembly.compileStreaming === "function"
    ? await WebAssembly.compileStreaming(fetch(url)).catch(bytes)
    : await bytes();
  await init({ module_or_path: compiled });
  const modes = [], names = {}, colors = {}, descriptions = {}, widths = {}, costs = {};
  for (const m of JSON.parse(modesJson())) {
    modes.push(m.name);
    names[m.name] = m.label;
    colors[m.name] = m.css;
    descriptions[m.name] = m.description;
    widths[m.name] = m.line_width;
    costs[m.name] = m.cost;
  }
  // Cards: name, label, display unit and scale, help, and whether they read as a change (%).
  const metrics = JSON.parse(metricsJson())
    .filter((m) => m.card)
    .map((m) => ({ name: m.name, label: m.label, unit: m.display_unit, scale: m.display_scale, relative: m.relative, help: `${m.help} (${m.sign})` }));
  // Sliders: a log slider moves the shown value's log10.
  const sliders = { scenario: [], arc: [] };
  for (const d of JSON.parse(tunablesJson())) {
    sliders[d.group === "arc" ? "arc" : "scenario"].push({
      path: d.path, label: d.label, unit: d.unit, scale: d.scale, step: d.step, digits: d.digits,
      log: d.log, when: d.when ?? undefined, tune: d.tune,
      // The range is in shown units.
      shownMin: d.min, shownMax: d.max,
      min: d.log ? Math.log10(d.min) : d.min, max: d.log ? Math.log10(d.max) : d.max,
    });
  }
  // ISO 2631-1 Annex C's comfort scale: [{label, from, to}], m/s².
  const comfortBands = JSON.parse(comfortJson());
  // Every metric, tunable and measured signal by name, with the unit it is shown in.
  const metricDefs = Object.fromEntries(JSON.parse(metricsJson()).map((m) => [m.name, m]));
  const tunableDefs = Object.fromEntries(JSON.parse(tunablesJson()).map((d) => [d.path, d]));
  const signals = Object.fromEntries(JSON.parse(signalsJson()).map((s) => [s.name, s]));
  // The time charts, in order: [{name, title, quantity, symbol, unit}].
  const charts = JSON.parse(chartsJson());
  // The scenario's choices: the ARC filter's kinds, the road classes.
  const choices = JSON.parse(choicesJson());
  // The signal chart's choices: every output series of a run, [{name, unit, title}].
  const series = JSON.parse(seriesJson());
  const tables = { series, choices, modes, names, colors, descriptions, widths, costs, metrics, sliders, comfortBands, metricDefs, tunableDefs, signals, charts, minGainMarginDb: minGainMarginDb() };
  shownTables = tables;
  return { tables, presets: JSON.parse(presetsJson()) };
}
