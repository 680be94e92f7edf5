// The settings panel: sliders built from the tunables table, the filter and PD switches, the
// shown modes; each input changes the state through `update`, and `syncControls` makes the
// panel show the state.
import { state, update } from "./state.js";
import { toSlider, fromSlider, get, set, clone, parseTyped } from "./format.js";
import { fmt, checkScenario } from "./model.js";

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
      // The value beside the slider is typed into as well (Enter or leaving it takes it,
      // Escape puts the value back), checked by the core's rules, the API's.
      wrap.innerHTML = `<div class="top"><label for="${id}">${def.label}</label>
        <span><input class="value" id="${id}-value" type="text" inputmode="decimal" spellcheck="false" autocomplete="off"
          aria-label="${def.label}, ${def.unit}" aria-describedby="${id}-error" title="Type a value in ${def.unit} and press Enter">
        <span class="unit">${def.unit}</span>
        <button class="reset" type="button" title="Reset to the preset's value" aria-label="Reset ${def.label}">↺</button></span></div>
        <input type="range" id="${id}" min="${def.min}" max="${def.max}" step="${def.step}">
        <div class="field-error" id="${id}-error" role="alert" hidden></div>
        <div class="flag" id="${id}-flag" hidden></div>`;
      const input = wrap.querySelector("input[type=range]");
      input.addEventListener("input", () => {
        set(state.scenario, def.path, fromSlider(def, Number(input.value)));
        fieldError(def, null);
        showValue(def);
        scenarioChanged();
      });
      const typed = wrap.querySelector("input.value");
      typed.addEventListener("change", () => takeTyped(def, typed.value));
      typed.addEventListener("keydown", (ev) => {
        if (ev.key === "Enter") takeTyped(def, typed.value);
        if (ev.key === "Escape") {
          fieldError(def, null);
          showValue(def, true);
        }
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

// The value beside a slider and the slider's spoken value (its unit with it: a log slider's
// own position is a logarithm). `force`: also while it is being typed into.
function showValue(def, force = false) {
  const v = get(state.scenario, def.path);
  const id = sliderId(def);
  const text = v === undefined ? "–" : fmt(v * (def.scale ?? 1), def.digits);
  const typed = $(id + "-value");
  if (typed && (force || document.activeElement !== typed || !typed.hasAttribute("aria-invalid"))) typed.value = text;
  $(id)?.setAttribute("aria-valuetext", `${text} ${def.unit}`);
}

// Take a typed value (in the shown unit): refused, with the rule at the field, if it is no
// number or the core's rules refuse the scenario it makes; else it is the value.
function takeTyped(def, text) {
  // The field showing the value as it stands (rewritten after a value was taken, then left):
  // nothing to take (else the value would be rounded to the digits shown).
  const typed = $(sliderId(def) + "-value");
  const now = get(state.scenario, def.path);
  if (!typed.hasAttribute("aria-invalid") && now !== undefined && text.trim() === fmt(now * (def.scale ?? 1), def.digits)) return;
  const shown = parseTyped(text);
  if (shown === null) {
    fieldError(def, `“${text}” is not a number`);
    return;
  }
  const stored = shown / (def.scale ?? 1);
  if (stored === get(state.scenario, def.path) && !$(sliderId(def) + "-value").hasAttribute("aria-invalid")) return;
  const candidate = clone(state.scenario);
  set(candidate, def.path, stored);
  try {
    checkScenario(JSON.stringify(candidate));
  } catch (e) {
    const mine = e.errors?.find((x) => x.path === def.path) ?? e.errors?.[0];
    fieldError(def, mine ? (mine.path === def.path ? mine.rule : `${mine.path} ${mine.rule}`) : String(e.message ?? e));
    return;
  }
  fieldError(def, null);
  set(state.scenario, def.path, stored);
  syncControls();
  scenarioChanged();
}

// A refused value's rule under its field (or none).
function fieldError(def, text) {
  const id = sliderId(def);
  const el = $(id + "-error");
  const typed = $(id + "-value");
  if (!el || !typed) return;
  el.hidden = !text;
  el.textContent = text ?? "";
  if (text) typed.setAttribute("aria-invalid", "true");
  else typed.removeAttribute("aria-invalid");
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
    fieldError(def, null);
    showValue(def, true);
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
