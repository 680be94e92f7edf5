// A measured run: imported as CSV into the page's session, overlaid dashed on the charts, and
// each shown mode's fit to it (RMS error, normalised RMS error, correlation, peak timing).
import { state, update, shownModes } from "./state.js";
import { fmt } from "./model.js";
import { showError } from "./status.js";
import { syncControls } from "./controls.js";

const $ = (id) => document.getElementById(id);

export function renderMeasured() {
  const box = $("measured-info");
  if (!state.measuredName) {
    box.replaceChildren();
    return;
  }
  const fit = JSON.parse(state.session.measuredFit(shownModes().join(",")));
  let rows = "";
  for (const m of shownModes()) {
    for (const f of fit[m] ?? []) {
      const { display_unit: unit, display_scale: scale } = state.tables.signals[f.signal];
      rows += `<tr><td><span class="m ${m}">${state.tables.names[m]}</span> ${f.signal}</td><td>${fmt(f.rms_error * scale, 3)} ${unit}</td>` +
        `<td>${f.normalized_rms_error == null ? "–" : (100 * f.normalized_rms_error).toFixed(0) + " %"}</td>` +
        `<td>${f.correlation == null ? "–" : f.correlation.toFixed(3)}</td>` +
        `<td>${f.peak_time_error == null ? "–" : (f.peak_time_error >= 0 ? "+" : "") + f.peak_time_error.toFixed(3) + " s"}</td></tr>`;
    }
  }
  // The file name is the user's text: set as text, never as markup.
  box.innerHTML = `<strong></strong>` +
    `<table class="fit"><thead><tr><th>simulated vs measured</th><th>RMS error</th><th title="RMS error over the measurement's spread">NRMSE</th><th>corr.</th><th title="time of the largest deviation, simulated minus measured">peak Δt</th></tr></thead><tbody>${rows}</tbody></table>`;
  box.querySelector("strong").textContent = state.measuredName;
}

async function importMeasured(file) {
  try {
    const info = JSON.parse(state.session.setMeasured(await file.text()));
    $("measured-clear").disabled = false;
    // The CSV's speed and road columns, if any, define the run.
    update({ measuredName: `${file.name}: ${info.samples} samples over ${info.duration.toFixed(2)} s (${info.signals.join(", ")})`, scenario: info.scenario });
    syncControls();
  } catch (e) {
    showError(e);
  }
}

function clearMeasured() {
  state.session.clearMeasured();
  $("measured-clear").disabled = true;
  $("measured-file").value = "";
  update({ measuredName: "", redraw: true });
}

export function wireMeasured() {
  $("measured-file").addEventListener("change", (ev) => { if (ev.target.files[0]) importMeasured(ev.target.files[0]); });
  $("measured-clear").addEventListener("click", clearMeasured);
}
