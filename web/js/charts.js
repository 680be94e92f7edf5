// The Tune view's time charts, drawn by the core (plotters on the canvases) with a legend and
// the cursor; under each, the value of every shown mode at the cursor. The core returns where
// it drew the plot, so pointer positions map to time exactly.
import { state, update, shownModes } from "./state.js";
import { timeAt } from "./format.js";
import { fmt } from "./model.js";
import { showError } from "./status.js";

const $ = (id) => document.getElementById(id);
// The time charts, in the core's order (charts::ChartKind).
const chartNames = () => state.tables.charts.map((c) => c.name);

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
export function drawChart(c, kind, modes, cursor, zoom = 1, compact = false) {
  const dpr = sizeCanvas(c);
  const drawn = JSON.parse(state.session.draw(c.id, kind, modes.join(","), cursor, dpr * zoom, compact));
  drawnOn[c.id] = { ...drawn, dpr };
  return drawn;
}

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
        const key = JSON.stringify([state.roadInputs, anyRun, state.cursor, cssBox(c), window.devicePixelRatio]);
        if (key === roadKey) continue;
        roadKey = key;
      }
      readouts.push([kind, drawChart(c, kind, modes, state.cursor)]);
    } catch (e) {
      roadKey = "";
      showError(e);
    }
  }
  for (const [kind, drawn] of readouts) {
    try {
      showReadout(kind, drawn);
    } catch (e) {
      showError(e);
    }
  }
}

// The readout under a chart: time and each line's value at the cursor, in the axis's unit.
function showReadout(kind, drawn) {
  const box = $("readout-" + kind);
  if (!box) return;
  if (!drawn.readout.length) {
    box.textContent = "Move the pointer over a chart to read values.";
    box.classList.add("empty");
    return;
  }
  box.classList.remove("empty");
  const unit = drawn.unit;
  box.replaceChildren();
  const t = document.createElement("span");
  t.className = "t";
  t.textContent = `t = ${state.cursor.toFixed(3)} s`;
  box.append(t);
  for (const r of drawn.readout) {
    const item = document.createElement("span");
    item.className = "item";
    item.style.color = r.color;
    item.textContent = `${r.label}: ${fmt(r.value, 3)} ${unit}`;
    box.append(item);
  }
}

// The time under the pointer on a chart canvas (null before it has drawn).
export function timeFromEvent(ev) {
  const c = ev.currentTarget;
  const d = drawnOn[c.id];
  if (!d) return null;
  return timeAt(d, ev.clientX - c.getBoundingClientRect().left, d.dpr);
}

export function wireCharts() {
  for (const kind of chartNames()) {
    const c = $("chart-" + kind);
    c.addEventListener("mousemove", (ev) => {
      const t = timeFromEvent(ev);
      if (t !== null) update({ cursor: t });
    });
  }
  // PNG export: the canvas as drawn (title, axes with units, legend and cursor included).
  document.querySelectorAll("button.png").forEach((b) => b.addEventListener("click", () => {
    $(b.dataset.canvas).toBlob((blob) => download(`${b.dataset.canvas}.png`, blob));
  }));
}

export function download(name, blob) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
