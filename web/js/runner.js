// Running the model as the inputs change. A cheap update (up to PAGE_BUDGET_SIM_S simulated
// seconds to re-run: two modes of a 10-s run, about 5 ms) runs on the page, where it redraws
// soonest. A larger one is shared: the Web Worker (worker.js) runs part of the stale modes on
// the other core while the page runs the rest, and the page draws once both are in; an update
// too large for that (a long run) goes to the worker whole, so the page never freezes. Inputs
// that arrive while a run computes are coalesced into one run of the latest state.
import { state, update } from "./state.js";
import { setStatus, showError, setWarnings } from "./status.js";
import { plausibilityJson, compiledModule } from "./model.js";

// Work up to which an update runs on the page (modes to re-run × run duration, simulated s).
// Measured run times would be a worse guide: a cold first run, or a slow run in the worker,
// would push cheap updates off the page for good.
const PAGE_BUDGET_SIM_S = 20;

// The worker's overhead (posting the scenario, packing and loading its runs back), in the unit
// of the modes' table's `cost`: no control's run.
const WORKER_OVERHEAD = 0.2;

// Split the stale modes between the page and the worker so that the later of the two ends
// soonest, the page's share within its budget; null when no split helps (then one side runs
// all). Few modes, so every partition is tried.
function share(stale, duration) {
  const cost = (ms) => ms.reduce((c, m) => c + state.tables.costs[m], 0);
  let best = null;
  for (let bits = 1; bits < (1 << stale.length) - 1; bits++) {
    const toWorker = stale.filter((_, i) => bits & (1 << i));
    const onPage = stale.filter((_, i) => !(bits & (1 << i)));
    if (onPage.length * duration > PAGE_BUDGET_SIM_S) continue;
    const span = Math.max(cost(onPage), cost(toWorker) + WORKER_OVERHEAD);
    if (!best || span < best.span) best = { onPage, toWorker, span };
  }
  return best;
}

let firstInput = 0;
// Whether a frame has begun since the last run ended (its results are on screen or about to
// be): an input then runs at once; one within the same frame waits for the next.
let presented = true;
let dirty = false;
let framePending = false;
let inFlight = false;
let worker = null; // the worker runner once its model has loaded (null: none yet, or failed)

const allModes = () => state.tables.modes.join(",");

// In a module Web Worker: it runs the stale modes in its own session and sends them back
// packed (or their errors); they load into the page's session. A rejection means the worker
// itself failed (the page validated the scenario; run failures come back as errors).
function workerRunner(onReady) {
  const w = new Worker(new URL("../worker.js", import.meta.url), { type: "module" });
  // First message: the page's compiled module (null: the worker loads its own).
  w.postMessage({ module: compiledModule() });
  const waiting = new Map();
  let next = 0;
  const runner = {
    kind: "worker",
    run(scenarioJson, stale) {
      return runner.runOnly(scenarioJson, stale).then(({ ms }) => {
        // Every run is in the page's session now: the summary computes nothing.
        return { ms, summary: JSON.parse(state.session.run(allModes())) };
      });
    },
    // Run `modes` in the worker and load them into the page's session (the message is posted
    // at once, so the page may compute meanwhile).
    runOnly(scenarioJson, modes) {
      const id = next++;
      return new Promise((resolve, reject) => {
        waiting.set(id, { resolve, reject });
        w.postMessage({ id, scenario: scenarioJson, modes: modes.join(",") });
      }).then(({ runs, errors, ms }) => {
        for (const m of modes) {
          if (runs[m]) state.session.loadRun(m, runs[m]);
          else state.session.failRun(m, errors[m] ?? "no result");
        }
        return { ms };
      });
    },
    // Its waiting requests are refused (none waits for ever), and it takes no more.
    stop() {
      fail("the simulation worker was stopped");
      w.terminate();
      runner.dead = true;
    },
    dead: false,
  };
  // A Monte Carlo study in the worker: progress through `onProgress`, then the report.
  runner.robust = (scenarioJson, specJson, onProgress) => {
    const id = next++;
    return new Promise((resolve, reject) => {
      waiting.set(id, { resolve, reject, onProgress });
      w.postMessage({ id, robust: { scenario: scenarioJson, spec: specJson } });
    });
  };
  // A share of a Monte Carlo study (samples from..to) in the worker: progress through
  // `onProgress(done)`, then the share's samples (JSON).
  runner.robustPart = (scenarioJson, specJson, from, to, onProgress) => {
    const id = next++;
    return new Promise((resolve, reject) => {
      waiting.set(id, { resolve, reject, onProgress });
      w.postMessage({ id, robustPart: { scenario: scenarioJson, spec: specJson, from, to } });
    });
  };
  // The presentation's figures (the core's study::story) in the worker.
  runner.story = (scenarioJson) => {
    const id = next++;
    return new Promise((resolve, reject) => {
      waiting.set(id, { resolve, reject });
      w.postMessage({ id, story: { scenario: scenarioJson } });
    });
  };
  w.onmessage = (ev) => {
    if (ev.data.ready) return onReady(runner);
    const { id, error } = ev.data;
    const x = waiting.get(id);
    if (!x) return;
    if (ev.data.progress) return x.onProgress?.(...ev.data.progress);
    if (ev.data.failed !== undefined) {
      waiting.delete(id);
      return x.reject(new Error(ev.data.failed));
    }
    if (ev.data.report !== undefined) {
      waiting.delete(id);
      return x.resolve(ev.data.report);
    }
    waiting.delete(id);
    if (error !== undefined) x.reject(new Error(error));
    else x.resolve(ev.data);
  };
  const fail = (what) => {
    for (const x of waiting.values()) x.reject(new Error(what));
    waiting.clear();
  };
  w.onerror = (ev) => {
    runner.dead = true;
    fail(ev.message ?? "error");
  };
  w.onmessageerror = () => fail("a message could not be read");
  return runner;
}

// On the page, in the drawing session itself (its scenario is already set by `frame`): one
// call runs the stale modes and returns the summary of all.
const page = {
  kind: "page",
  async run() {
    const t0 = performance.now();
    const summary = JSON.parse(state.session.run(allModes()));
    return { ms: performance.now() - t0, summary };
  },
};

// A failure of the page's share of a split run (not the worker's).
class PageError {
  constructor(error) { this.error = error; }
}

// Shared between the page and the worker: the worker's share is posted first, the page runs
// its own meanwhile, and the summary is taken once the worker's runs are loaded.
function splitRunner(parts) {
  return {
    kind: "split",
    async run(scenarioJson) {
      const t0 = performance.now();
      const away = worker.runOnly(scenarioJson, parts.toWorker);
      try {
        state.session.run(parts.onPage.join(","));
      } catch (error) {
        // The page's own share failed: the worker is not to blame (its share still lands).
        await away.catch(() => {});
        throw new PageError(error);
      }
      await away;
      return { ms: performance.now() - t0, summary: JSON.parse(state.session.run(allModes())) };
    },
  };
}

// Start the worker unless `inline` (every run on the page, for comparison).
export function startRunner(inline) {
  if (inline) return;
  try {
    workerRunner((r) => {
      worker = r;
      if (state.view === "design" || state.present) prepareRobust();
    });
  } catch (_) { /* no module workers here: every run on the page */ }
}

// Ask for a run of the current state. An input in a frame after the last run's runs at once
// (that run is on screen); inputs within the frame of a run are coalesced into one run on the
// next animation frame, so no frame computes a result it never shows.
export function schedule() {
  if (!dirty) firstInput = performance.now();
  dirty = true;
  if (framePending) return;
  // (A hidden page draws no frames: its inputs run at once, as they would wait for ever.)
  if (presented || document.hidden) {
    frame();
    return;
  }
  framePending = true;
  requestAnimationFrame(frame);
}

function endRun() {
  presented = false;
  requestAnimationFrame(() => { presented = true; });
}

function frame() {
  framePending = false;
  if (!dirty || inFlight) return; // a run in flight picks the latest inputs up when it ends
  dirty = false;
  const json = JSON.stringify(state.scenario);
  let stale;
  try {
    // Validates here too (a bad value is reported at once) and says which runs it leaves stale.
    stale = state.session.setScenario(json).split(",").filter(Boolean);
  } catch (e) {
    endRun();
    return showError(e);
  }
  const duration = state.scenario.sim.duration;
  const work = stale.length * duration;
  const parts = worker && work > PAGE_BUDGET_SIM_S ? share(stale, duration) : null;
  const runner = parts ? splitRunner(parts) : worker && work > PAGE_BUDGET_SIM_S ? worker : page;
  inFlight = true;
  // The road, machine and time base the runs are computed for (the road chart's inputs; the
  // scenario may move on while a run is in the worker).
  const roadInputs = JSON.stringify([state.scenario.road, state.scenario.vehicle, state.scenario.sim]);
  runner.run(json, stale).then(
    ({ ms, summary }) => {
      summary.recomputed = stale;
      const t1 = performance.now();
      try {
        update({ last: summary, roadInputs });
      } catch (e) {
        showError(e);
      }
      const t2 = performance.now();
      report(summary, ms, runner.kind, t2 - t1);
      // Each update's input-to-redrawn time, a User Timing measure: the browser's performance
      // tools show it (and the browser benchmark reads it).
      performance.measure("ridelab:update", { start: firstInput, end: performance.now(), detail: { run: ms, draw: t2 - t1, where: runner.kind } });
      // The first screen (cards and charts drawn with results), from navigation: the first-screen
      // benchmark reads it.
      if (!performance.getEntriesByName("ridelab:first-screen").length) performance.mark("ridelab:first-screen");
    },
    (e) => {
      if (e instanceof PageError) {
        showError(e.error);
      } else if (runner !== page && worker) {
        worker.stop();
        worker = null;
        setStatus(`The simulation worker failed (${e.message}); running on the page instead.`, true);
        dirty = true;
      } else {
        showError(e);
      }
    },
  ).finally(() => {
    inFlight = false;
    endRun();
    if (dirty) frame();
  });
}

function report(summary, ms, where, drawMs) {
  const { modes, names } = state.tables;
  // Said whether the run failed or not: an implausible value often explains a failure.
  try {
    setWarnings(JSON.parse(plausibilityJson(JSON.stringify(state.scenario))));
  } catch {
    setWarnings([]);
  }
  const failed = modes.filter((m) => summary.results[m].error);
  if (failed.length) {
    setStatus(failed.map((m) => `${names[m]}: ${summary.results[m].error}`).join(" · "), true);
    return;
  }
  const re = summary.recomputed.length ? `re-ran ${summary.recomputed.map((m) => names[m]).join(", ")}` : "reused every run";
  const place = { worker: " (in the background)", split: " (on the page and in the background at once)" }[where] ?? "";
  setStatus(`${re} in ${ms.toFixed(1)} ms${place}, drew in ${drawMs.toFixed(1)} ms`, false, { quiet: true });
}

// The Monte Carlo studies' workers beyond the page's one: one a core (at most MC_WORKERS in
// all), started when a view with a study opens (or at the first study) and kept.
const MC_WORKERS = 8;
let extraWorkers = null;
const mcCores = () => Math.min(MC_WORKERS, navigator.hardwareConcurrency || 1);

// Start the Monte Carlo pool's extra workers ahead of a study (the Design view and the
// presentation have one): a study would otherwise wait for them to start and instantiate the
// page's module. Only once the page's worker is up (its module compiled, which they are
// handed), and again after one failed (it is replaced).
export function prepareRobust() {
  if (!worker?.robustPart || mcCores() < 2) return [];
  extraWorkers = (extraWorkers ?? []).filter((w) => !w.dead);
  while (extraWorkers.length < mcCores() - 1) extraWorkers.push(workerRunner(() => {}));
  return extraWorkers;
}

// A Monte Carlo study (JSON report text): split over a worker a core when the machine has more
// than one (each a share of the samples, drawn from their own indices, so that the shares are
// the whole study's samples; the core summarises them as one), in the one worker otherwise,
// else on the page.
export async function robust(scenarioJson, specJson, onProgress) {
  const samples = JSON.parse(specJson).samples;
  if (worker?.robustPart && mcCores() > 1 && samples >= 2 * mcCores()) {
    const pool = [worker, ...prepareRobust()];
    const cuts = pool.map((_, k) => Math.round((k * samples) / pool.length)).concat(samples);
    const done = pool.map(() => 0);
    const shares = await Promise.all(pool.map((w, k) => w.robustPart(scenarioJson, specJson, cuts[k], cuts[k + 1], (d) => {
      done[k] = d;
      onProgress(done.reduce((a, b) => a + b, 0), samples);
    })));
    const { robustSummary } = await import("../pkg/ridelab_browser.js");
    return robustSummary(scenarioJson, specJson, `[${shares.join(",")}]`);
  }
  if (worker?.robust) return worker.robust(scenarioJson, specJson, onProgress);
  const { robustStudy } = await import("../pkg/ridelab_browser.js");
  return robustStudy(scenarioJson, specJson, onProgress);
}

// The presentation's figures for a scenario (JSON text of the core's study::story): its ARC at
// the edge of stability and on the faster valve. In the worker when there is one (about a
// dozen runs), else on the page.
export async function story(scenarioJson) {
  if (worker?.story) return worker.story(scenarioJson);
  const { storyJson } = await import("../pkg/ridelab_browser.js");
  return storyJson(scenarioJson);
}
