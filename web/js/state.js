// The app's one state object, and `update(change)`, the one way to change it: it applies the
// change and tells the views what to re-render. The DOM is a view of this state; no view
// keeps state of its own beyond its drawing caches.

export const state = {
  // The model (web/pkg) and its tables, set once at start (model.js).
  session: null,
  tables: null, // {modes, names, colors, metrics, sliders: {scenario, arc}}
  presets: [],
  preset: null, // the entry "reset" returns to (a preset, or the opened saved scenario)
  scenario: null, // the current scenario (object)
  last: null, // the last summary of the shown runs (Session.run)
  // What is shown.
  view: "tune", // tune | demo | design
  present: false, // the full-screen presentation
  // The presentation: its scene (index into present.js's SCENES), whether scenes advance by
  // themselves at the end of each loop, and its exaggeration of the vertical motions (auto:
  // chosen from the run, present.js's SHARE).
  scene: 0,
  autoAdvance: false,
  presentEx: { auto: true, value: 1 },
  shown: {}, // by mode: every mode of the model's table, shown at start (app.js)
  // One cursor for every view: the charts' cursor and the animation's clock, s (NaN: none).
  cursor: NaN,
  // The Tune view's time charts: the shared time window ([t0, t1] s; null: the whole run),
  // the cursor pinned by a click (else it follows the pointer), the second cursor (s).
  zoom: null,
  // The output series the signal chart shows (the core's series table).
  signal: "pitch_rate",
  cursorPinned: false,
  twoCursors: false,
  cursorB: NaN,
  playing: false,
  demo: { mode: "arc", ghost: false, exaggerate: 5, speed: 1 },
  // Server side.
  opened: null, // {id, revision, name}: the saved scenario open
  measuredName: "",
  sweep: null, // {axes, batch}: the last sweep's result
  // Runs kept to compare with, mirroring the core session's (kept.js): each
  // {name, scenario, metrics: {mode: metrics}, shown, baseline}.
  kept: [],
};

const listeners = [];

// `fn(changed, state)` after every update; `changed` holds the keys that were set.
export function subscribe(fn) {
  listeners.push(fn);
}

// Apply `change` (an object of state keys) and notify the views.
export function update(change) {
  Object.assign(state, change);
  for (const fn of listeners) fn(change, state);
}

export const shownModes = () => state.tables.modes.filter((m) => state.shown[m]);
