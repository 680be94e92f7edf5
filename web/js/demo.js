// The Demo view (the side view with a player) and the presentation: full screen, the story at
// a glance. Both run on the one cursor (state.cursor) as their clock.
import { state, update } from "./state.js";
import { seriesOf, drawMachine, fit } from "./scene.js";
import { sizeCanvas, drawChart } from "./charts.js";
import { headline } from "./cards.js";
import { showError } from "./status.js";
import { pct } from "./format.js";

const $ = (id) => document.getElementById(id);
const clockOf = () => (Number.isFinite(state.cursor) ? state.cursor : 0);

// ---- the clock ----------------------------------------------------------------------------
let playStart = 0;
let playFrom = 0;
let loop = 0; // the one pending animation frame (0: none)

export function play(on) {
  if (on && clockOf() >= state.scenario.sim.duration - 1e-9) update({ cursor: 0 });
  playFrom = clockOf();
  playStart = performance.now();
  update({ playing: on });
  cancelAnimationFrame(loop);
  loop = on ? requestAnimationFrame(tick) : 0;
}

function tick(now) {
  loop = 0;
  if (!state.playing) return;
  const T = state.scenario.sim.duration;
  let t = playFrom + ((now - playStart) / 1000) * state.demo.speed;
  if (t >= T) {
    // The presentation loops; the Demo view stops at the end.
    if (state.present) {
      playFrom = 0;
      playStart = now;
      t = 0;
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
    if (ghost) drawMachine(ctx, seriesOf("none"), t, at, colors.none, 0.35, ex);
    drawMachine(ctx, seriesOf(mode), t, at, colors[mode], 1, ex, !ghost);
    label(ctx, dpr, box.x, ghost ? `${names[mode]} over no control (faint)` : names[mode], mode);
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
    ctx.fillText(`cab RMS ${r.metrics.cabin_acc_rms.toFixed(2)} m/s²${extra}`, x + 10 * dpr, 44 * dpr);
  }
}

// ---- the presentation -------------------------------------------------------------------
// The story in one screen: the headline (our reductions against no control, the thesis's
// beside them), no control and the chosen controller side by side in sync, and the cab
// acceleration of both as a strip chart with the cursor.
export function drawPresent() {
  if (!state.present || !state.last) return;
  const { names, colors } = state.tables;
  const other = state.demo.mode;
  const rows = headline();
  const head = $("p-headline");
  head.replaceChildren();
  for (const h of rows) {
    const div = document.createElement("div");
    div.className = `p-line ${h.mode}`;
    div.innerHTML = `<span class="who"></span><span class="num"></span><span class="what">cab vibration</span><span class="num"></span><span class="what">load pressure</span>`;
    div.querySelector(".who").textContent = names[h.mode];
    const [cab, pl] = div.querySelectorAll(".num");
    cab.textContent = h.cab ?? "–";
    pl.textContent = h.pl ?? "–";
    for (const el of [cab, pl]) el.classList.toggle("worse", el.textContent.startsWith("+"));
    if (h.warn.length) div.title = h.warn.join("; ");
    head.append(div);
  }
  const thesis = (state.preset.thesis ?? []).map((f) => `${names[f.mode]} ${pct(f.cabin_acc_rms)} cab vibration, ${pct(f.pressure_load_rms)} load pressure`);
  $("p-thesis").textContent = thesis.length ? `The thesis (its simulation): ${thesis.join("; ")}. Ours: vs no control on the same road.` : "Changes against no control on the same road.";
  $("p-title").textContent = state.preset.description;
  // The two machines.
  const c = $("p-stage");
  const dpr = sizeCanvas(c);
  const ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  const t = clockOf();
  const ex = state.demo.exaggerate;
  const pad = 12 * dpr, top = 40 * dpr;
  ["none", other].forEach((mode, i) => {
    const box = { x: pad + i * (c.width / 2), y: top, w: c.width / 2 - 2 * pad, h: c.height - top - pad };
    drawMachine(ctx, seriesOf(mode), t, fit(box), colors[mode], 1, ex);
    ctx.fillStyle = colors[mode];
    ctx.font = `600 ${Math.round(Math.max(18, c.height / dpr / 14) * dpr)}px system-ui, sans-serif`;
    ctx.fillText(names[mode], box.x + 8 * dpr, top - 8 * dpr);
  });
  $("p-clock").textContent = `t = ${t.toFixed(2)} s · motions ×${ex} about the static pose`;
  try {
    // Type scaled with the screen: 1 at 1280 px wide, 1.5 at 1920.
    drawChart($("p-strip"), "cabin", ["none", other], t, Math.max(1, window.innerWidth / 1280));
  } catch (e) {
    showError(e);
  }
}

// Enter or leave the presentation (from a click: full screen needs a user gesture).
export async function togglePresent() {
  const on = !state.present;
  update({ present: on });
  if (!on) play(false);
  try {
    if (on && !document.fullscreenElement) await document.documentElement.requestFullscreen();
    if (!on && document.fullscreenElement) await document.exitFullscreen();
  } catch (_) { /* full screen refused: the layout still fills the window */ }
  if (on && !state.playing) play(true);
}

export function wireDemo() {
  $("play").addEventListener("click", () => play(!state.playing));
  $("p-play").addEventListener("click", () => play(!state.playing));
  $("p-exit").addEventListener("click", togglePresent);
  $("present").addEventListener("click", togglePresent);
  // Esc (or the browser) leaving full screen ends the presentation: one source of truth.
  document.addEventListener("fullscreenchange", () => {
    if (!document.fullscreenElement && state.present) {
      update({ present: false });
      play(false);
    }
  });
  document.addEventListener("keydown", (ev) => {
    if (ev.key !== "Escape" || !state.present) return;
    update({ present: false });
    play(false);
    if (document.fullscreenElement) document.exitFullscreen().catch(() => {});
  });
  $("scrub").addEventListener("input", () => update({ cursor: Number($("scrub").value) }));
  $("speed").addEventListener("change", () => update({ demo: { ...state.demo, speed: Number($("speed").value) } }));
  $("exaggerate").addEventListener("change", () => update({ demo: { ...state.demo, exaggerate: Number($("exaggerate").value) } }));
  $("demo-mode").addEventListener("change", () => update({ demo: { ...state.demo, mode: $("demo-mode").value } }));
  $("ghost").addEventListener("change", () => update({ demo: { ...state.demo, ghost: $("ghost").checked } }));
}

// The player's controls show the state.
export function syncPlayer() {
  const label = state.playing ? "❚❚ Pause" : "▶ Play";
  $("play").textContent = label;
  $("p-play").textContent = label;
  $("speed").value = String(state.demo.speed);
  $("exaggerate").value = String(state.demo.exaggerate);
  $("demo-mode").value = state.demo.mode;
  $("ghost").checked = state.demo.ghost;
  $("scrub").max = state.scenario.sim.duration;
}
