// The settings panel: sliders built from the tunables table, the filter and PD switches, the
// shown modes; each input changes the state through `update`, and `syncControls` makes the
// panel show the state.
import { state, update } from "./state.js";
import { toSlider, fromSlider, get, set } from "./format.js";
import { fmt } from "./model.js";

const $ = (id) => document.getElementById(id);
const sliderId = (def) => "s-" + def.path.replaceAll(".", "-");

// A scenario change from a control: the scenario object is edited in place, then announced.
export function scenarioChanged() {
  update({ scenario: state.scenario });
}

export function buildSliders() {
  for (const f of state.tables.choices.filter) $("filter-kind").append(new Option(f.label, f.value));
  for (const r of state.tables.choices.road_class) $("road-class").append(new Option(r, r));
  const groups = [["scenario-sliders", state.tables.sliders.scenario], ["arc-sliders", state.tables.sliders.arc]];
  for (const [box, defs] of groups) {
    const container = $(box);
    container.replaceChildren();
    for (const def of defs) {
      const id = sliderId(def);
      const wrap = document.createElement("div");
      wrap.className = "slider";
      wrap.dataset.path = def.path;
      wrap.innerHTML = `<div class="top"><label for="${id}">${def.label}</label>
        <span><output id="${id}-out" for="${id}"></output> <span class="unit">${def.unit}</span>
        <button class="reset" type="button" title="Reset to the preset's value" aria-label="Reset ${def.label}">↺</button></span></div>
        <input type="range" id="${id}" min="${def.min}" max="${def.max}" step="${def.step}">
        <div class="flag" id="${id}-flag" hidden></div>`;
      const input = wrap.querySelector("input");
      input.addEventListener("input", () => {
        set(state.scenario, def.path, fromSlider(def, Number(input.value)));
        showValue(def);
        scenarioChanged();
      });
      wrap.querySelector(".reset").addEventListener("click", () => {
        set(state.scenario, def.path, get(state.preset.scenario, def.path));
        syncControls();
        scenarioChanged();
      });
      container.append(wrap);
    }
  }
  $("filter-kind").addEventListener("change", () => { state.scenario.arc.filter = $("filter-kind").value; scenarioChanged(); });
  $("road-class").addEventListener("change", () => { state.scenario.road.front.class = $("road-class").value; scenarioChanged(); });
  $("pd-enabled").addEventListener("change", () => { state.scenario.arc.pd_enabled = $("pd-enabled").checked; scenarioChanged(); });
  for (const m of state.tables.modes) {
    $("show-" + m).addEventListener("change", () => update({ shown: { ...state.shown, [m]: $("show-" + m).checked } }));
  }
}

function showValue(def) {
  const v = get(state.scenario, def.path);
  const out = $(sliderId(def) + "-out");
  if (out) out.textContent = v === undefined ? "–" : fmt(v * (def.scale ?? 1), def.digits);
}

// Make every control show the state (after a preset, a saved scenario, a link, a sweep pick).
export function syncControls() {
  const s = state.scenario;
  const kind = s.road.front.kind;
  for (const def of [...state.tables.sliders.scenario, ...state.tables.sliders.arc]) {
    const input = $(sliderId(def));
    const applies = !def.when || def.when === kind;
    input.closest(".slider").hidden = !applies;
    if (!applies) continue;
    input.value = toSlider(def, get(s, def.path));
    showValue(def);
  }
  $("road-class-row").hidden = kind !== "iso8608";
  if (kind === "iso8608") $("road-class").value = s.road.front.class;
  $("filter-kind").value = s.arc.filter;
  $("pd-enabled").checked = s.arc.pd_enabled;
  for (const m of state.tables.modes) $("show-" + m).checked = state.shown[m];
}

// A warning under a slider (the instability flag on the ARC gains), or none.
export function flagSlider(path, text) {
  const el = $("s-" + path.replaceAll(".", "-") + "-flag");
  if (!el) return;
  el.hidden = !text;
  el.textContent = text ?? "";
}
