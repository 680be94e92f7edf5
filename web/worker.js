// RideLab simulation worker: runs the model (wasm-core) off the page's thread, so that the
// page stays responsive while a run is computing. It keeps its own Session (which reuses the
// runs a change did not affect) and sends back the summary and each re-run mode's packed run,
// which the page loads into its drawing Session.
import init, { Session } from "./pkg/ridelab_core.js";

let session = null;
const ready = init().then(() => {
  session = new Session();
  self.postMessage({ ready: true });
});

self.onmessage = async (ev) => {
  // `pack`: the modes the page lacks. They are sent back whether this session re-ran them or
  // reused its own runs (the page may have run other values of them meanwhile).
  const { id, scenario, modes, pack } = ev.data;
  try {
    await ready;
    const t0 = performance.now();
    session.setScenario(scenario);
    const result = JSON.parse(session.run(modes));
    const ms = performance.now() - t0;
    const runs = {};
    const transfer = [];
    for (const m of new Set([...pack, ...result.recomputed])) {
      if (result.results[m].error) continue;
      const packed = session.packRun(m);
      runs[m] = packed;
      transfer.push(packed.buffer);
    }
    self.postMessage({ id, result, runs, ms }, transfer);
  } catch (e) {
    // The page validated the scenario and run failures come back in `results`: an exception
    // here means the worker itself is broken, and the page falls back to running itself.
    self.postMessage({ id, error: "the simulation worker failed: " + String(e?.message ?? e) });
  }
};
