// RideLab browser app (interim): runs the chosen preset inside WASM and shows the metrics.
import init, { presetsJson, runReport, modelVersion } from "./pkg/ridelab_core.js";

const METRICS = [
  ["cabin_acc_rms", "cab vertical acceleration RMS", "m/s²", 1],
  ["cabin_acc_peak_to_peak", "cab acceleration peak-to-peak", "m/s²", 1],
  ["pressure_load_rms", "load pressure p_L RMS", "bar", 1e-5],
  ["boom_angle_max_dev_deg", "boom angle, largest deviation", "°", 1],
  ["boom_angle_final_dev_deg", "boom angle, final deviation", "°", 1],
  ["iso_aw", "ISO 2631-1 a_w (Wk)", "m/s²", 1],
  ["iso_vdv", "ISO 2631-1 VDV", "m/s^1.75", 1],
];

const status = document.getElementById("status");
const select = document.getElementById("preset");

function show(report) {
  const body = document.querySelector("#metrics tbody");
  body.replaceChildren();
  for (const [key, label, unit, scale] of METRICS) {
    const tr = document.createElement("tr");
    const cells = [label, unit];
    for (const mode of ["none", "arc", "prc"]) {
      const v = report.results[mode].metrics[key] * scale;
      let text = v.toFixed(3);
      const red = report.reductions[mode]?.[key];
      if (red !== undefined && !key.startsWith("boom")) text += ` (${red > 0 ? "+" : ""}${red.toFixed(1)} %)`;
      cells.push(text);
    }
    for (const c of cells) {
      const td = document.createElement("td");
      td.textContent = c;
      tr.append(td);
    }
    body.append(tr);
  }
}

async function main() {
  try {
    await init();
  } catch (e) {
    status.textContent = "Could not load the model (web/pkg missing? run cargo xtask serve)";
    status.classList.add("error");
    return;
  }
  document.getElementById("model-version").textContent = modelVersion();
  const presets = JSON.parse(presetsJson());
  for (const p of presets) {
    const o = document.createElement("option");
    o.value = p.name;
    o.textContent = p.name;
    select.append(o);
  }
  const runSelected = () => {
    const p = presets.find((x) => x.name === select.value);
    document.getElementById("description").textContent = p.description;
    const t0 = performance.now();
    try {
      const report = JSON.parse(runReport(JSON.stringify(p.scenario), "none,arc,prc", false, 1));
      show(report);
      status.textContent = `Ran three modes in ${(performance.now() - t0).toFixed(0)} ms`;
      status.classList.remove("error");
    } catch (e) {
      status.textContent = `Run failed: ${e.message ?? e}`;
      status.classList.add("error");
    }
  };
  select.addEventListener("change", runSelected);
  runSelected();
}

main();
