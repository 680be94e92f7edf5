// RideLab browser app: wires the views (js/) to the one state object. The model runs in WASM
// (wasm-core, web/pkg): on the page for cheap updates, in a Web Worker for long ones
// (js/runner.js); the charts are drawn by the core (plotters-canvas). Every change goes
// through `update` (js/state.js); the subscriber below decides what re-renders.
import { state, update, subscribe } from "./js/state.js";
import { loadModel, Session, modelVersion } from "./js/model.js";
import { clone, encodeShare, decodeShare } from "./js/format.js";
import { setStatus, endLoading } from "./js/status.js";
import { buildSliders, syncControls } from "./js/controls.js";
import { schedule, startRunner, prepareRobust } from "./js/runner.js";
import { drawCharts, wireCharts, download, onCanvasResize, syncZoomBar } from "./js/charts.js";
import { renderCards } from "./js/cards.js";
import { drawDemo, wireDemo, syncPlayer, play } from "./js/demo.js";
import { drawPresent, wirePresent, syncPresentPlayer, SCENES } from "./js/present.js";
import { drawLocusView, drawRobustView, drawSpectrumView, drawSweepView, fillSweepControls, resetSweepRanges } from "./js/design.js";
import { wireSaved, api, openSaved, refreshSaved } from "./js/saved.js";
import { wireAutotune, drawFrontView } from "./js/autotune.js";
import { renderMeasured, wireMeasured } from "./js/measured.js";
import { wireKept } from "./js/kept.js";

const $ = (id) => document.getElementById(id);
const VIEWS = ["tune", "demo", "design"];

// ---- what re-renders on which change ------------------------------------------------------
function render(ch) {
  if ("scenario" in ch) schedule();
  if ("preset" in ch) {
    $("preset").value = state.preset.base ?? state.preset.name;
    $("preset-description").textContent = state.preset.description;
  }
  if ("present" in ch) document.body.classList.toggle("present", state.present);
  if ("view" in ch || "present" in ch) {
    for (const v of VIEWS) document.body.classList.toggle(`view-${v}`, v === state.view);
    for (const v of VIEWS) {
      $(`${v}-view`).hidden = state.present || v !== state.view;
      $(`tab-${v}`).classList.toggle("active", v === state.view);
      $(`tab-${v}`).setAttribute("aria-pressed", String(v === state.view));
    }
    $("present-view").hidden = !state.present;
    $("present").setAttribute("aria-pressed", String(state.present));
    if (state.view === "design" || state.present) prepareRobust();
  }
  const results = ["last", "shown", "measuredName", "kept"].some((k) => k in ch);
  if (results) {
    if (state.last) endLoading();
    renderCards();
    renderMeasured();
  }
  const layout = results || ["view", "present", "demo", "redraw", "scene", "presentEx", "autoAdvance"].some((k) => k in ch);
  if (["zoom", "twoCursors"].some((k) => k in ch)) syncZoomBar();
  if (layout || ["cursor", "cursorB", "zoom", "twoCursors", "signal"].some((k) => k in ch)) {
    drawCharts();
    drawDemo();
    drawPresent();
  }
  if (["last", "view", "present", "redraw"].some((k) => k in ch)) drawLocusView();
  if (["last", "view", "present", "redraw", "shown"].some((k) => k in ch)) drawSpectrumView();
  if (["view", "present", "redraw"].some((k) => k in ch)) drawRobustView();
  if (["sweep", "view", "present", "redraw"].some((k) => k in ch)) drawSweepView();
  if (["view", "present", "redraw"].some((k) => k in ch)) drawFrontView();
  if ("opened" in ch && !state.opened) {
    // Back on a preset: no saved scenario is open any more.
    $("save-rev").disabled = true;
    $("saved").value = "";
    $("revisions").replaceChildren(new Option("latest", ""));
    $("saved-info").textContent = "";
  }
  if (["playing", "demo", "scenario", "view", "present"].some((k) => k in ch)) {
    syncPlayer();
    syncPresentPlayer();
  }
  if (["last", "view", "shown", "demo"].some((k) => k in ch)) updateShareLink();
}

// ---- the share link: preset, scenario, view and shown modes -------------------------------
// The address bar holds it, rewritten once a drag pauses (browsers throttle frequent history
// updates, and encoding the scenario costs every frame).
let shareTimer = 0;
// What a share link holds: the preset, the scenario, the view, the shown modes, the side
// view's comparison, and the saved scenario revision the settings came from.
function shareObject() {
  const modes = state.tables.modes.filter((m) => state.shown[m]);
  const obj = { preset: state.preset.base ?? state.preset.name, scenario: state.scenario, view: state.view, modes, compare: state.demo.mode };
  if (state.opened) obj.opened = { id: state.opened.id, revision: state.opened.at ?? state.opened.revision };
  return obj;
}
function shareText() {
  return "s=" + encodeShare(shareObject());
}
function updateShareLink() {
  clearTimeout(shareTimer);
  shareTimer = setTimeout(() => history.replaceState(null, "", "#" + shareText()), 150);
}
function readShare() {
  const m = location.hash.match(/s=([A-Za-z0-9_-]+)/);
  if (!m) return null;
  const shared = decodeShare(m[1]);
  if (!shared) setStatus("The link's settings could not be read; showing the defaults.", true);
  return shared;
}

function choosePreset(name, scenarioOverride) {
  const preset = state.presets.find((p) => p.name === name) ?? state.presets[0];
  let scenario = clone(preset.scenario);
  if (scenarioOverride) {
    // A link's scenario may be partial or wrong: the model resolves it (missing fields take
    // the defaults) or refuses it, and the page then starts from the preset.
    try {
      state.session.setScenario(JSON.stringify(scenarioOverride));
      scenario = JSON.parse(state.session.scenario());
    } catch (e) {
      setStatus(`The link's scenario was refused (${e.message}); showing the preset.`, true);
    }
  }
  update({ preset, scenario, opened: null });
  syncControls();
}

// Every control and colour that names a mode, from the model's mode table: the Shown
// checkboxes, the side view's and the heatmap's choices, and each mode's colour wherever a
// mode's name is its class. No control is the reference the others are compared with.
function buildModes() {
  const { modes, names, colors, descriptions } = state.tables;
  state.shown = Object.fromEntries(modes.map((m) => [m, true]));
  const controlled = modes.filter((m) => m !== "none");
  for (const m of modes) {
    const label = document.createElement("label");
    label.className = `mode ${m}`;
    label.title = descriptions[m];
    label.innerHTML = `<input type="checkbox" id="show-${m}" checked> <span></span>`;
    label.querySelector("span").textContent = names[m];
    $("show-modes").append(label);
  }
  for (const m of controlled) $("demo-mode").append(new Option(names[m], m));
  for (const m of [...controlled, "none"]) $("sw-mode").append(new Option(names[m], m));
  const style = document.createElement("style");
  style.textContent = modes
    .map((m) => `:root { --${m}: ${colors[m]}; } .mode.${m}, .card .m.${m}, .p-line.${m} .who, .p-tag.${m} .who { color: var(--${m}); }`)
    .join("\n");
  document.head.append(style);
}

async function main() {
  let model;
  try {
    model = await loadModel();
  } catch (e) {
    setStatus("Could not load the simulation model (web/pkg missing: start with `cargo xtask serve`).", true);
    return;
  }
  performance.mark("ridelab:model-loaded");
  Object.assign(state, { tables: model.tables, presets: model.presets, session: new Session() });
  subscribe(render);
  buildModes();
  startRunner(new URLSearchParams(location.search).has("inline"));
  $("model-version").textContent = modelVersion();
  $("preset").replaceChildren(...state.presets.map((p) => new Option(p.name, p.name)));
  buildSliders();
  wireCharts();
  wireDemo();
  wirePresent();
  const savedListed = wireSaved();
  wireMeasured();
  fillSweepControls();
  wireAutotune();
  wireKept();
  $("preset").addEventListener("change", () => choosePreset($("preset").value));
  $("reset-all").addEventListener("click", () => {
    update({ scenario: clone(state.preset.scenario) });
    syncControls();
  });
  // A short link stored on the server (the long form, which needs no server, if it cannot be).
  $("share").addEventListener("click", async () => {
    let url = location.origin + location.pathname + "#" + shareText();
    let kind = "Share link (long form: the server did not store it)";
    try {
      const link = await api("POST", "/links", shareObject());
      url = location.origin + link.path;
      kind = "Short share link";
    } catch (_) { /* the long form */ }
    $("share-url").value = url;
    $("share-url").hidden = false;
    try { await navigator.clipboard.writeText(url); setStatus(`${kind} copied to the clipboard: ${url}`); }
    catch (_) { setStatus(`${kind}: ${url}`); }
  });
  $("export-csv").addEventListener("click", () => download(`ridelab-${state.preset.name}.csv`, new Blob([state.session.csv()], { type: "text/csv" })));
  for (const v of VIEWS) $(`tab-${v}`).addEventListener("click", () => update({ view: v }));
  window.addEventListener("resize", () => update({ redraw: true }));
  onCanvasResize(() => update({ redraw: true }));
  // The opening state: a shared link's, else case 1 (ride control at its best among the
  // thesis's cases); `?view=` opens a view.
  // A short link (`/l/{code}` redirects to `?link={code}`): its settings from the server.
  const code = new URLSearchParams(location.search).get("link");
  let shared = null;
  if (code) {
    try { shared = (await api("GET", `/links/${encodeURIComponent(code)}`)).settings; }
    catch (e) { setStatus(`The share link ${code} could not be opened (${e.message}); showing the defaults.`, true); }
  } else shared = readShare();
  // Set before the first render: the shown modes and the demo's comparison.
  if (Array.isArray(shared?.modes)) state.shown = Object.fromEntries(state.tables.modes.map((m) => [m, shared.modes.includes(m)]));
  if (state.tables.modes.includes(shared?.compare) && shared.compare !== "none") state.demo = { ...state.demo, mode: shared.compare };
  choosePreset(shared?.preset ?? "case1", shared?.scenario);
  // The saved scenario the settings came from: opened (its name, description and the next
  // revision saved on it), then the shared settings laid over it.
  if (shared?.opened) {
    const scenario = clone(state.scenario);
    try {
      await openSaved(shared.opened.id, shared.opened.revision);
      await savedListed;
      await refreshSaved(shared.opened.id);
      update({ scenario });
      syncControls();
    } catch (e) {
      setStatus(`The saved scenario the link came from could not be opened (${e.message}); its settings are shown.`, true);
    }
  }
  resetSweepRanges();
  const wanted = new URLSearchParams(location.search).get("view") ?? shared?.view;
  if (wanted === "demo") update({ view: "demo", cursor: 1.5 });
  else if (VIEWS.includes(wanted)) update({ view: wanted });
  else update({ view: "tune" });
  // `?present` (or `?present=N`, scene N): straight into the presentation at t = 0 (full
  // screen needs a click: the layout still fills the window); `&auto`: scenes on a timer.
  const params = new URLSearchParams(location.search);
  if (params.has("present")) {
    const n = Number(params.get("present"));
    const scene = Number.isInteger(n) && n >= 1 && n <= SCENES.length ? n - 1 : 0;
    update({ present: true, scene, cursor: 0, autoAdvance: params.has("auto") });
    play(true);
  }
  // Applied: the address bar keeps the share link only (a reload reopens what is shown).
  if (location.search) history.replaceState(null, "", location.pathname + location.hash);
}

// A failure while setting the page up is said, not left as a page that never finishes loading.
main().catch((e) => setStatus(`The page could not start: ${e?.message ?? e}`, true));
