// The Demo view (the side view with a player) and the clock it shares with the presentation
// (present.js): both run on the one cursor (state.cursor).
import { state, update } from "./state.js";
import { seriesOf, drawMachine, fit } from "./scene.js";
import { sizeCanvas } from "./charts.js";
import { pct } from "./format.js";
import { shownMetric } from "./model.js";

const $ = (id) => document.getElementById(id);
const clockOf = () => (Number.isFinite(state.cursor) ? state.cursor : 0);

// ---- the clock ----------------------------------------------------------------------------
let playStart = 0;
let playFrom = 0;
let loop = 0; // the one pending animation frame (0: none)
let looped = () => {};

// `f` runs each time the presentation's loop starts over.
export function onLoop(f) {
  looped = f;
}

export function play(on) {
  if (on && clockOf() >= state.scenario.sim.duration - 1e-9) update({ cursor: 0 });
  playFrom = clockOf();
  playStart = performance.now();
  update({ playing: on });
  cancelAnimationFrame(loop);
  loop = on ? requestAnimationFrame(tick) : 0;
}

// A new playback speed that keeps the clock where it is: the time played so far is rebased
// on the current instant, so only the rate changes.
export function setSpeed(speed) {
  playFrom = clockOf();
  playStart = performance.now();
  update({ demo: { ...state.demo, speed } });
}

// Jump the clock to `t` (s), playing on from there if it plays.
export function seek(t) {
  const T = state.scenario.sim.duration;
  playFrom = Math.min(T, Math.max(0, t));
  playStart = performance.now();
  update({ cursor: playFrom });
}

function tick(now) {
  loop = 0;
  if (!state.playing) return;
  const T = state.scenario.sim.duration;
  // (A frame's timestamp may precede a seek's own instant by a little: never before t = 0.)
  let t = Math.max(0, playFrom + ((now - playStart) / 1000) * state.demo.speed);
  if (t >= T) {
    // The presentation loops; the Demo view stops at the end.
    if (state.present) {
      playFrom = 0;
      playStart = now;
      t = 0;
      looped();
    } else {
      update({ cursor: T, playing: false });
      return;
    }
  }
  update({ cursor: t });
  loop = requestAnimationFrame(tick);
}

// ---- the Demo view ------------------------------------------------------------------------
export function drawDemo() {
  if (state.view !== "demo" || state.present || !state.last) return;
  const c = $("demo");
  const dpr = sizeCanvas(c);
  const ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  const t = clockOf();
  const { names, colors } = state.tables;
  const { mode: other, ghost, exaggerate: ex } = state.demo;
  const pad = 10 * dpr, top = 56 * dpr;
  const panels = ghost
    ? [{ mode: other, box: { x: pad, y: top, w: c.width - 2 * pad, h: c.height - top - pad } }]
    : ["none", other].map((mode, i) => ({ mode, box: { x: pad + i * (c.width / 2), y: top, w: c.width / 2 - 2 * pad, h: c.height - top - pad } }));
  for (const { mode, box } of panels) {
    const at = fit(box);
    drawMachine(ctx, seriesOf(mode), t, at, colors[mode], { ex });
    // Overlaid: no control's outline on top, so that neither machine hides the other.
    if (ghost) drawMachine(ctx, seriesOf("none"), t, at, colors.none, { ex, road: false, outline: true });
    label(ctx, dpr, box.x, ghost ? `${names[mode]}, no control dashed over it` : names[mode], mode);
  }
  ctx.fillStyle = "#475569";
  ctx.font = `${Math.round(12 * dpr)}px system-ui, sans-serif`;
  ctx.textAlign = "right";
  ctx.fillText(`vertical motions ×${ex} about the static pose, the road's height too`, c.width - pad, c.height - pad);
  ctx.textAlign = "left";
  $("clock").textContent = `${t.toFixed(2)} s`;
  $("scrub").value = t;
}

function label(ctx, dpr, x, title, mode) {
  const r = state.last.results[mode];
  ctx.fillStyle = state.tables.colors[mode];
  ctx.font = `600 ${Math.round(16 * dpr)}px system-ui, sans-serif`;
  ctx.fillText(title, x + 10 * dpr, 24 * dpr);
  if (r?.metrics) {
    const red = state.last.reductions[mode]?.cabin_acc_rms;
    ctx.font = `${Math.round(13 * dpr)}px system-ui, sans-serif`;
    ctx.fillStyle = "#0f172a";
    const extra = red === undefined ? "" : ` (${pct(red)})`;
    ctx.fillText(`cab RMS ${shownMetric("cabin_acc_rms", r.metrics.cabin_acc_rms, 2)}${extra}`, x + 10 * dpr, 44 * dpr);
  }
}

export function wireDemo() {
  $("play").addEventListener("click", () => play(!state.playing));
  $("scrub").addEventListener("input", () => update({ cursor: Number($("scrub").value) }));
  $("speed").addEventListener("change", () => setSpeed(Number($("speed").value)));
  $("exaggerate").addEventListener("change", () => update({ demo: { ...state.demo, exaggerate: Number($("exaggerate").value) } }));
  $("demo-mode").addEventListener("change", () => update({ demo: { ...state.demo, mode: $("demo-mode").value } }));
  $("ghost").addEventListener("change", () => update({ demo: { ...state.demo, ghost: $("ghost").checked } }));
}

// The player's controls show the state.
export function syncPlayer() {
  const label = state.playing ? "❚❚ Pause" : "▶ Play";
  $("play").textContent = label;
  $("speed").value = String(state.demo.speed);
  $("exaggerate").value = String(state.demo.exaggerate);
  $("demo-mode").value = state.demo.mode;
  $("ghost").checked = state.demo.ghost;
  $("scrub").max = state.scenario.sim.duration;
}
