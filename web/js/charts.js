// The Tune view's time charts, drawn by the core (plotters on the canvases) with a legend and
// the cursor; under each, the value of every shown mode at the cursor. The core returns where
// it drew the plot, so pointer positions map to time exactly.
import { state, update, shownModes } from "./state.js";
import { timeAt } from "./format.js";
import { fmt } from "./model.js";
import { showError } from "./status.js";

const $ = (id) => document.getElementById(id);
// The time charts, in the core's order (charts::ChartKind), then the chosen signal's.
const chartNames = () => [...state.tables.charts.map((c) => c.name), "signal"];

// Each canvas's CSS box (px) as a ResizeObserver last reported it. Reading a box (clientWidth)
// after the page changed forces a layout of the whole page there and then, and a redraw changes
// the page (cards, readouts, the presentation's texts). So a redraw reads no box; a canvas not yet
// seen at a size is read (once it has one, it is observed), and a box that changes asks for a
// redraw (before the frame is painted: a draw at a stale size, e.g. a view shown again after a
// resize while hidden, is redrawn in the same frame).
const boxes = new WeakMap();
let resized = () => {};
// (A hidden canvas reports 0 × 0: its last box is kept until it is shown again. A change is
// one of device pixels, what the backing store is sized to.)
const observer = typeof ResizeObserver === "function"
  ? new ResizeObserver((entries) => {
    const dpr = window.devicePixelRatio || 1;
    const px = (b) => `${Math.round(b[0] * dpr)}x${Math.round(b[1] * dpr)}`;
    let changed = false;
    for (const e of entries) {
      const box = [e.contentRect.width, e.contentRect.height];
      if (!(box[0] > 0 && box[1] > 0)) continue;
      const old = boxes.get(e.target);
      changed ||= !old || px(old) !== px(box);
      boxes.set(e.target, box);
    }
    if (changed) resized();
  })
  : null;

// `f` runs when an observed canvas's box changes (the app redraws).
export function onCanvasResize(f) {
  resized = f;
}

function cssBox(c) {
  const known = boxes.get(c);
  if (known) return known;
  const box = [c.clientWidth, c.clientHeight];
  if (observer && box[0] > 0 && box[1] > 0) {
    observer.observe(c);
    boxes.set(c, box);
  }
  return box;
}

// Size a canvas's backing store to its CSS box × the device pixel ratio; returns the ratio.
export function sizeCanvas(c) {
  const dpr = window.devicePixelRatio || 1;
  const [cw, ch] = cssBox(c);
  const w = Math.round(cw * dpr);
  const h = Math.round(ch * dpr);
  if (c.width !== w || c.height !== h) {
    c.width = w;
    c.height = h;
  }
  return dpr;
}

// What each canvas last drew (the core's `Drawn`: plot rectangle, time range, readout).
const drawnOn = {};
// The road chart depends on the road, the machine and the time base only: an ARC or PRC
// slider leaves it as drawn.
let roadKey = "";

// Draw time chart `kind` on canvas `c` for `modes`; returns the core's Drawn. `zoom` enlarges
// type and lines (the presentation's strip chart, read from across a room).
// `compact`: no title, the y axis named by its symbol (the most room for the lines).
// `view`: the second cursor (`cursorB`, s) and the time window (`window`: [t0, t1] s).
export function drawChart(c, kind, modes, cursor, zoom = 1, compact = false, view = {}) {
  const dpr = sizeCanvas(c);
  const [t0, t1] = view.window ?? [NaN, NaN];
  const at = new Float64Array([cursor, view.cursorB ?? NaN, t0, t1]);
  const drawn = JSON.parse(kind === "signal"
    ? state.session.drawSignal(c.id, state.signal, modes.join(","), at, dpr * zoom)
    : state.session.draw(c.id, kind, modes.join(","), at, dpr * zoom, compact));
  drawnOn[c.id] = { ...drawn, dpr };
  return drawn;
}

// What the Tune view's charts show of time: the shared window and the cursors.
const tuneView = () => ({ window: state.zoom, cursorB: state.twoCursors ? state.cursorB : NaN });

export function drawCharts() {
  if (!state.last || state.view !== "tune" || state.present) return;
  const modes = shownModes();

  // The readouts are written once every chart is drawn: a canvas's font is resolved against the
  // page's styles, so setting one after a change to the page recomputes them (a chart's text
  // between two readouts' writes cost a style recalculation a chart).
  const readouts = [];
  for (const kind of chartNames()) {
    const c = $("chart-" + kind);
    try {
      if (kind === "road") {
        const anyRun = modes.some((m) => state.last.results[m]?.metrics);
        const key = JSON.stringify([state.roadInputs, anyRun, state.cursor, tuneView(), cssBox(c), window.devicePixelRatio]);
        if (key === roadKey) continue;
        roadKey = key;
      }
      readouts.push([kind, drawChart(c, kind, modes, state.cursor, 1, false, tuneView())]);
    } catch (e) {
      roadKey = "";
      showError(e);
    }
  }
  // A window left from a longer run (another preset, a shorter duration) is taken back inside
  // this run's span (or dropped), and the charts drawn again with it.
  const full = drawnOn["chart-cabin"]?.t_full;
  if (state.zoom && full && (state.zoom[0] < full[0] - 1e-9 || state.zoom[1] > full[1] + 1e-9)) {
    const [a, b] = full;
    const w = state.zoom[1] - state.zoom[0];
    const lo = Math.max(a, Math.min(state.zoom[0], b - w));
    state.zoom = w >= b - a ? null : [lo, lo + w];
    syncZoomBar();
    return drawCharts();
  }
  for (const [kind, drawn] of readouts) {
    try {
      showReadout(kind, drawn);
    } catch (e) {
      showError(e);
    }
  }
}

// The readout under a chart: time and each line's value at the cursor (and at the second
// cursor, with the differences), in the axis's unit; without a cursor, each line's range over
// the time shown (the chart's text summary, which its canvas names as its description).
function showReadout(kind, drawn) {
  const box = $("readout-" + kind);
  if (!box) return;
  const unit = drawn.unit;
  const item = (text, color) => {
    const el = document.createElement("span");
    el.className = "item";
    if (color) el.style.color = color;
    el.textContent = text;
    return el;
  };
  box.replaceChildren();
  if (!drawn.readout.length && !drawn.readout_b.length) {
    box.classList.add("empty");
    const [a, b] = drawn.t_range;
    const t = document.createElement("span");
    t.className = "t";
    t.textContent = `${fmt(a, 2)}–${fmt(b, 2)} s:`;
    box.append(t);
    for (const e of drawn.extent) {
      box.append(item(`${e.label} ${fmt(e.min, 3)} to ${fmt(e.max, 3)} ${unit}`));
    }
    if (!drawn.extent.length) box.append(item("no run shown"));
    return;
  }
  box.classList.remove("empty");
  const two = drawn.readout_b.length > 0 && drawn.readout.length > 0;
  const t = document.createElement("span");
  t.className = "t";
  const tb = state.cursorB;
  t.textContent = two
    ? `A ${fmt(state.cursor, 3)} s · B ${fmt(tb, 3)} s · Δt = ${fmt(tb - state.cursor, 3)} s`
    : `t = ${fmt(drawn.readout.length ? state.cursor : tb, 3)} s`;
  box.append(t);
  const bByLabel = new Map(drawn.readout_b.map((r) => [r.label, r]));
  for (const r of drawn.readout.length ? drawn.readout : drawn.readout_b) {
    const b = two ? bByLabel.get(r.label) : null;
    const text = b
      ? `${r.label}: ${fmt(r.value, 3)} → ${fmt(b.value, 3)}, Δ ${fmt(b.value - r.value, 3)} ${unit}`
      : `${r.label}: ${fmt(r.value, 3)} ${unit}`;
    box.append(item(text, r.color));
  }
}

// The time under the pointer on a chart canvas (null before it has drawn).
export function timeFromEvent(ev) {
  const c = ev.currentTarget;
  const d = drawnOn[c.id];
  if (!d) return null;
  return timeAt(d, ev.clientX - c.getBoundingClientRect().left, d.dpr);
}

// The time at a pointer event's x on its chart, unclamped (null before the chart has drawn).
function timeAtX(c, clientX) {
  const d = drawnOn[c.id];
  return d ? timeAt(d, clientX - c.getBoundingClientRect().left, d.dpr, false) : null;
}

// The window [t0, t1] made to lie inside the run's span and be at least a few samples wide;
// null when it covers the whole run.
function clampWindow(c, t0, t1) {
  const d = drawnOn[c.id];
  const [a, b] = d?.t_full ?? [t0, t1];
  const least = Math.max(20 * (state.scenario?.sim?.output_dt ?? 0.001), 1e-3);
  let w = Math.max(least, t1 - t0);
  if (w >= b - a) return null;
  let lo = Math.min(Math.max(t0, a), b - w);
  return [lo, lo + w];
}

// Zoom the shared time window by `factor` (below 1: in) about time `at`.
function zoomAbout(c, at, factor) {
  const d = drawnOn[c.id];
  if (!d) return;
  const [t0, t1] = state.zoom ?? d.t_full;
  const w = (t1 - t0) * factor;
  const f = (at - t0) / (t1 - t0);
  update({ zoom: clampWindow(c, at - f * w, at - f * w + w) });
}

// The Tune view's charts: the pointer moves the cursor; a click pins it (with two cursors on,
// it moves the nearer of A and B); the wheel zooms time about the pointer and a drag pans it,
// Shift+drag zooms to the span dragged, a double click shows the whole run again; all time
// charts share the window. A focused chart takes the keys: ← → move the cursor (Shift: ten
// times as far, Alt: cursor B), + − zoom, 0 resets.
export function wireCharts() {
  let drag = null;
  // The signal chart: any output series of the runs (the core's series table).
  const pick = $("signal-name");
  for (const sig of state.tables.series) pick.append(new Option(`${sig.title} (${sig.name}, ${sig.unit})`, sig.name));
  pick.value = state.signal;
  pick.addEventListener("change", () => update({ signal: pick.value }));
  const band = $("zoom-band");
  for (const kind of chartNames()) {
    const c = $("chart-" + kind);
    c.tabIndex = 0;
    c.setAttribute("role", "img");
    c.setAttribute("aria-describedby", "readout-" + kind);
    c.addEventListener("mousemove", (ev) => {
      if (drag) return;
      const t = timeFromEvent(ev);
      if (t !== null && !state.cursorPinned) update({ cursor: t });
    });
    c.addEventListener("mousedown", (ev) => {
      if (ev.button !== 0) return;
      const t = timeAtX(c, ev.clientX);
      if (t === null) return;
      drag = { c, x: ev.clientX, t, box: ev.shiftKey, window: state.zoom ?? drawnOn[c.id].t_full, moved: false };
      // (No text selection while dragging; the chart takes the focus, and with it the keys.)
      ev.preventDefault();
      c.focus({ preventScroll: true });
    });
    c.addEventListener("wheel", (ev) => {
      const t = timeAtX(c, ev.clientX);
      if (t === null) return;
      ev.preventDefault();
      zoomAbout(c, t, ev.deltaY < 0 ? 0.8 : 1.25);
    }, { passive: false });
    c.addEventListener("dblclick", () => update({ zoom: null }));
    c.addEventListener("keydown", (ev) => {
      const d = drawnOn[c.id];
      if (!d) return;
      const [t0, t1] = d.t_range;
      const step = (t1 - t0) / 100 * (ev.shiftKey ? 10 : 1);
      const key = ev.key;
      const b = ev.altKey && state.twoCursors;
      const at = b ? state.cursorB : state.cursor;
      const from = Number.isFinite(at) ? at : (t0 + t1) / 2;
      const clamp = (t) => Math.min(t1, Math.max(t0, t));
      if (key === "ArrowLeft" || key === "ArrowRight") {
        const t = clamp(from + (key === "ArrowLeft" ? -step : step));
        update(b ? { cursorB: t } : { cursor: t, cursorPinned: true });
      } else if (key === "+" || key === "=") zoomAbout(c, from, 0.8);
      else if (key === "-" || key === "_") zoomAbout(c, from, 1.25);
      else if (key === "0" || key === "Home") update({ zoom: null });
      else if (key === "Escape") update({ cursorPinned: false });
      else return;
      ev.preventDefault();
    });
  }
  // A drag whose release was missed (the window lost the pointer) ends, not pans on.
  window.addEventListener("blur", () => {
    drag = null;
    band.hidden = true;
  });
  window.addEventListener("mousemove", (ev) => {
    if (!drag) return;
    if (ev.isTrusted && ev.buttons === 0) {
      drag = null;
      band.hidden = true;
      return;
    }
    const { c } = drag;
    const d = drawnOn[c.id];
    if (Math.abs(ev.clientX - drag.x) > 3) drag.moved = true;
    if (!drag.moved || !d) return;
    if (drag.box) {
      // The span dragged, shown as a band over the chart.
      const r = c.getBoundingClientRect();
      const host = c.closest(".charts").getBoundingClientRect();
      const [x0, x1] = [Math.min(drag.x, ev.clientX), Math.max(drag.x, ev.clientX)];
      Object.assign(band.style, { left: `${x0 - host.left}px`, width: `${x1 - x0}px`, top: `${r.top - host.top}px`, height: `${r.height}px` });
      band.hidden = false;
      return;
    }
    // Pan: the time under the pointer stays under it.
    const [w0, w1] = drag.window;
    const [left, , right] = d.plot;
    const dt = ((ev.clientX - drag.x) * d.dpr) / Math.max(1, right - left) * (w1 - w0);
    update({ zoom: clampWindow(c, w0 - dt, w1 - dt) });
  });
  window.addEventListener("mouseup", (ev) => {
    if (!drag) return;
    const { c } = drag;
    const was = drag;
    drag = null;
    band.hidden = true;
    if (was.moved && was.box) {
      const t = timeAtX(c, ev.clientX);
      if (t !== null) update({ zoom: clampWindow(c, Math.min(was.t, t), Math.max(was.t, t)) });
    } else if (!was.moved) {
      // A click: the cursor pinned there (with two cursors, the nearer one moves).
      const t = was.t;
      if (state.twoCursors && Number.isFinite(state.cursorB) && Math.abs(t - state.cursorB) < Math.abs(t - state.cursor)) {
        update({ cursorB: t });
      } else update({ cursor: t, cursorPinned: true });
    }
  });
  $("zoom-reset").addEventListener("click", () => update({ zoom: null, cursorPinned: false }));
  $("two-cursors").addEventListener("change", () => {
    const on = $("two-cursors").checked;
    const d = drawnOn["chart-cabin"];
    const [t0, t1] = state.zoom ?? d?.t_full ?? [0, 1];
    // B starts two thirds along the time shown, A (pinned) a third along unless it is set.
    const a = Number.isFinite(state.cursor) ? state.cursor : t0 + (t1 - t0) / 3;
    update({ twoCursors: on, cursorPinned: on || state.cursorPinned, cursor: a, cursorB: on ? (a < t0 + (t1 - t0) * 2 / 3 ? t0 + (t1 - t0) * 2 / 3 : t0 + (t1 - t0) / 3) : NaN });
  });
  // PNG export: the canvas as drawn (title, axes with units, legend and cursor included).
  document.querySelectorAll("button.png").forEach((b) => b.addEventListener("click", () => {
    $(b.dataset.canvas).toBlob((blob) => download(`${b.dataset.canvas}.png`, blob));
  }));
}

// The zoom toolbar follows the state.
export function syncZoomBar() {
  $("zoom-reset").disabled = !state.zoom;
  $("two-cursors").checked = !!state.twoCursors;
  const [t0, t1] = state.zoom ?? [];
  $("zoom-info").textContent = state.zoom ? `showing ${fmt(t0, 3)}–${fmt(t1, 3)} s` : "whole run";
}

export function download(name, blob) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
