// The model (wasm-core, web/pkg) and the tables every view is built from: modes, metrics and
// tunables come from the core's one table each (modes::MODES, metrics::METRICS,
// tunables::TUNABLES), never from a second copy here.
import init, { presetsJson, modesJson, metricsJson, tunablesJson, comfortJson, comfort, modelVersion, Session, drawSweep, drawRobust, drawFront, objectivesJson, sweepValues, formatNumber } from "../pkg/ridelab_browser.js";

export { Session, drawSweep, drawRobust, drawFront, objectivesJson, modelVersion, comfort, sweepValues };

// A number as the page shows it, `digits` after the point (the core's one rule, as the charts'
// ticks): "7.94e-8", "1.235", "–" when not finite.
export const fmt = (v, digits) => formatNumber(v, digits);

// Load the module and read its tables; throws if web/pkg is missing.
export async function loadModel() {
  await init();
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
  return { tables: { modes, names, colors, descriptions, widths, costs, metrics, sliders, comfortBands }, presets: JSON.parse(presetsJson()) };
}
