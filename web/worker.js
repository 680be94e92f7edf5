// RideLab simulation worker: runs the model (wasm-core) off the page's thread, so that the
// page stays responsive while a run is computing. It keeps its own Session and sends back
// each requested mode's packed run (or its error), which the page loads into its drawing
// Session.
import init, { Session, robustStudy, robustSamples, storyJson } from "./pkg/ridelab_browser.js";

let session = null;
// The page's first message is its compiled module (js/runner.js): instantiated here, its code
// is shared with the page's, not compiled again; without one, the worker loads the module.
const ready = new Promise((resolve) => self.addEventListener("message", (ev) => resolve(ev.data.module), { once: true }))
  .then((module) => init(module ? { module_or_path: module } : undefined))
  .then(() => {
    session = new Session();
    self.postMessage({ ready: true });
  });

self.onmessage = async (ev) => {
  if ("module" in ev.data) return;
  if (ev.data.robust) return robust(ev.data);
  if (ev.data.robustPart) return robustPart(ev.data);
  if (ev.data.story) return story(ev.data);
  // `modes`: the modes the page lacks; each comes back packed, or as its error.
  const { id, scenario, modes } = ev.data;
  try {
    await ready;
    const t0 = performance.now();
    session.setScenario(scenario);
    const result = JSON.parse(session.run(modes));
    const ms = performance.now() - t0;
    const runs = {};
    const errors = {};
    const transfer = [];
    for (const m of modes.split(",").filter(Boolean)) {
      if (result.results[m].error) {
        errors[m] = result.results[m].error;
        continue;
      }
      const packed = session.packRun(m);
      runs[m] = packed;
      transfer.push(packed.buffer);
    }
    self.postMessage({ id, runs, errors, ms }, transfer);
  } catch (e) {
    // The page validated the scenario and run failures come back in `errors`: an exception
    // here means the worker itself is broken, and the page falls back to running itself.
    self.postMessage({ id, error: String(e?.message ?? e) });
  }
};

// A Monte Carlo study: progress messages while it runs, then its report (or its error).
async function robust({ id, robust: { scenario, spec } }) {
  try {
    await ready;
    const report = robustStudy(scenario, spec, (done, total) => self.postMessage({ id, progress: [done, total] }));
    self.postMessage({ id, report });
  } catch (e) {
    self.postMessage({ id, failed: String(e?.message ?? e) });
  }
}

// A share of a Monte Carlo study (samples `from` to `to`): progress as samples finish, then the
// share's samples (JSON) for the page to summarise with the other workers' shares.
async function robustPart({ id, robustPart: { scenario, spec, from, to } }) {
  try {
    await ready;
    const report = robustSamples(scenario, spec, from, to, (done) => self.postMessage({ id, progress: [done] }));
    self.postMessage({ id, report });
  } catch (e) {
    self.postMessage({ id, failed: String(e?.message ?? e) });
  }
}

// The presentation's figures (edge of stability, faster valve): the report is their JSON.
async function story({ id, story: { scenario } }) {
  try {
    await ready;
    self.postMessage({ id, report: storyJson(scenario) });
  } catch (e) {
    self.postMessage({ id, failed: String(e?.message ?? e) });
  }
}
