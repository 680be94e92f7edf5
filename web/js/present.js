// The presentation: the story told in scenes, full screen, for a room. Every number comes from
// the current scenario's live runs (state.last), the core's study of it (runner.story: the
// loop at the edge of stability, the faster valve) and a Monte Carlo study (runner.robust);
// none is typed in. The machines share one exaggeration, chosen from the no-control run so
// that its cab's travel takes SHARE of the picture, and a vibration meter (ISO 2631-1's running
// a_w on Annex C's comfort scale) stands beside each.
import { state, update } from "./state.js";
import { seriesOf, runningAwOf, drawMachine, fit, roofTop, roofExcursion } from "./scene.js";
import { sizeCanvas, drawChart } from "./charts.js";
import { play, setSpeed, seek, onLoop } from "./demo.js";
import { pct } from "./format.js";
import { showError } from "./status.js";
import { comfort, drawRobust, fmt, shownMetric, shownTunable } from "./model.js";
import { robust, story } from "./runner.js";

const $ = (id) => document.getElementById(id);
const clockOf = () => (Number.isFinite(state.cursor) ? state.cursor : 0);

// The no-control cab's travel over the run, as a share of the stage's height.
export const SHARE = 0.2;
// The exaggerations offered (+/−), and the speeds ([ and ]).
const STEPS = [1, 2, 3, 5, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 150, 200, 300, 500];
const SPEEDS = [0.25, 0.5, 1, 2];
// The Monte Carlo study behind the robustness scene: machines drawn, seed.
const ROBUST = { samples: 40, seed: 1 };
// The cab roof's trail: how many seconds of its path it shows.
const TRAIL_S = 2.5;
// Comfort bands' colours on the meters, mildest first (none is a mode's colour).
const BAND_COLORS = ["#bbf7d0", "#d9f99d", "#fde68a", "#fdba74", "#fca5a5", "#ef4444"];

// ---- what the scenes say --------------------------------------------------------------------
const names = () => state.tables.names;
const metricsOf = (m) => state.last?.results[m]?.metrics;
const invalid = (m) => (state.last?.warnings?.[m] ?? []).filter((w) => w.invalid);
const change = (m, key) => state.last?.reductions[m]?.[key];
const thesisOf = (m) => (state.preset.thesis ?? []).find((f) => f.mode === m);
const speed = () => shownTunable("road.speed", state.scenario.road.speed, 0);
const margin = () => `${fmt(state.tables.minGainMarginDb, 0)} dB`;

// A headline cell: a number and what it measures; `invalid` strikes it through (never green).
const cell = (num, what, bad = false, change = null) => ({ num, what, bad, change });
function changeCells(m) {
  const bad = invalid(m).length > 0;
  const of = (key, what) => cell(pct(change(m, key)) ?? "–", what, bad, change(m, key) ?? null);
  return [of("cabin_acc_rms", "cab vibration"), of("pressure_load_rms", "load pressure")];
}
const changeLine = (m) => ({ mode: m, cells: changeCells(m), warn: invalid(m).map((w) => w.message), kinds: invalid(m).map((w) => w.kind) });

// The thesis's figures for a mode, with why ours differ.
function thesisNote(m) {
  const f = thesisOf(m);
  if (!f) return null;
  const said = `The thesis (its simulation): ${names()[m]} ${pct(f.cabin_acc_rms)} cab vibration, ${pct(f.pressure_load_rms)} load pressure.`;
  if (m !== "arc") return said;
  const edge = figures.story?.edge;
  const gm = state.last?.gain_margin?.margin_db;
  const ours = invalid("arc").length || !(gm >= state.tables.minGainMarginDb)
    ? `these settings are themselves near the limit${Number.isFinite(gm) ? ` (gain margin ${fmt(gm, 1)} dB)` : ""}`
    : `our settings keep a ${margin()} gain margin (${fmt(gm, 1)} dB)`;
  const why = edge
    ? ` Its load pressure figure needs a loop at the edge of oscillation: at ${fmt(edge.gain / edge.critical_gain, 2)} of the critical gain ours gives ${pct(edge.cabin_acc_rms)} / ${pct(edge.pressure_load_rms)}; ${ours}.`
    : figures.story ? ` Its load pressure figure needs a loop at the edge of oscillation; ${ours}.` : " (Computing the edge of stability…)";
  return said + why;
}

export const SCENES = [
  {
    key: "problem",
    name: "The problem",
    stage: ["none"],
    strip: ["none"],
    say() {
      const x = metricsOf("none");
      return {
        title: `Without ride control, one bump at ${speed()} keeps the cab and the boom shaking`,
        lines: x ? [{ mode: "none", cells: [cell(shownMetric("iso_aw", x.iso_aw, 2), `a_w, ${comfort(x.iso_aw)}`), cell(shownMetric("pressure_load_peak_to_peak", x.pressure_load_peak_to_peak, 1), "load pressure swing")] }] : [],
        notes: [`A ${fmt(state.scenario.vehicle.chassis_mass / 1000 + state.scenario.vehicle.implement_mass / 1000 + state.scenario.payload.mass / 1000, 0)} t wheel loader has no suspension: its tyres are its only springs. ${state.preset.description}.`],
      };
    },
  },
  {
    key: "arc",
    name: "Active ride control",
    stage: ["none", "arc"],
    strip: ["none", "arc"],
    say() {
      const v = figures.story?.valve_frequency ?? state.scenario.valve.natural_frequency / (2 * Math.PI);
      return {
        title: "Active ride control moves the boom against the bounce",
        lines: metricsOf("arc") ? [changeLine("arc")] : [],
        notes: [
          `ARC needs no added hydraulics: the boom's own proportional valve (${fmt(v, 0)} Hz), a load-pressure sensor and a controller (a high-pass filter on the load pressure drives the valve; a PD loop holds the boom's angle).`,
          thesisNote("arc"),
        ].filter(Boolean),
      };
    },
  },
  {
    key: "prc",
    name: "Passive against active",
    stage: ["arc", "prc"],
    strip: ["none", "arc", "prc"],
    say() {
      const a = metricsOf("arc"), p = metricsOf("prc");
      const fast = figures.story?.faster_valve;
      const drift = a && p ? ` Over the run its boom sinks ${fmt(Math.abs(p.boom_angle_final_dev_deg), 2)}°, ARC's ${fmt(Math.abs(a.boom_angle_final_dev_deg), 2)}°.` : "";
      return {
        title: "Passive ride control damps more here, with hardware of its own",
        lines: ["prc", "arc"].filter(metricsOf).map(changeLine),
        notes: [
          `PRC adds an accumulator precharged for one load, an orifice and a switching valve: cost, weight and room on the machine, sized once.${drift}`,
          `ARC adds a sensor and software: gains that change with load and speed.${fast ? ` A faster valve buys more: ${fmt(fast.frequency, 0)} Hz keeps the same ${margin()} margin at ${pct(fast.cabin_acc_rms)} cab vibration, ${pct(fast.pressure_load_rms)} load pressure.` : ""}`,
          thesisNote("prc"),
        ].filter(Boolean),
      };
    },
  },
  {
    key: "robust",
    name: "Across machines",
    stage: ["none", "arc"],
    strip: "robust",
    say() {
      const r = figures.robust;
      const beats = r?.beats.find((b) => b.metric === "cabin_acc_rms");
      const share = (v) => (v == null ? "–" : `${Math.round(100 * v)} %`);
      const lines = beats
        ? [
          { mode: "arc", cells: [cell(share(beats.arc_vs_none), `of ${r.samples} machines: less cab vibration than no control`)] },
          { mode: "prc", cells: [cell(share(beats.prc_vs_none), "of them")] },
        ]
        : [];
      return {
        title: "Across machines and uses, not one lucky case",
        lines,
        notes: [r
          ? `${r.samples} machines drawn (seed ${r.seed}) from stated spreads of tyre stiffness and damping, oil stiffness, valve bandwidth, speed and bump (docs/model.md §17), each run without control, with ARC and with PRC. ARC beats PRC in ${share(beats?.arc_vs_prc)} of them.`
          : `Drawing ${ROBUST.samples} machines from stated spreads of tyres, oil, valve, speed and bump… ${figures.robustProgress ?? ""}`],
      };
    },
  },
];

// ---- the live figures: the core's story of this scenario and a Monte Carlo study ------------
const figures = { storyFor: "", story: null, robustFor: "", robust: null, robustProgress: "" };
// The scenario the figures are for, as text: encoded once per summary, not every frame.
let keyFor = null;
let keyText = "";
const key = () => {
  if (keyFor !== state.last) {
    keyFor = state.last;
    keyText = JSON.stringify(state.scenario);
  }
  return keyText;
};

function refreshFigures() {
  const k = key();
  if (figures.storyFor !== k) {
    figures.storyFor = k;
    figures.story = null;
    story(k).then((text) => {
      if (figures.storyFor === k) {
        figures.story = JSON.parse(text);
        drawPresent();
      }
    }, (e) => {
      // Shown without the study's figures (the notes say so in general terms).
      if (figures.storyFor === k) figures.story = { edge: null, faster_valve: null };
      showError(e);
    });
  }
  if (figures.robustFor !== k && SCENES[state.scene]?.key === "robust") {
    figures.robustFor = k;
    figures.robust = null;
    figures.robustProgress = "";
    robust(k, JSON.stringify(ROBUST), (done, total) => {
      figures.robustProgress = `${done} / ${total}`;
      if (figures.robustFor === k) writeText();
    }).then((text) => {
      if (figures.robustFor === k) {
        figures.robust = JSON.parse(text);
        drawPresent();
      }
    }, (e) => {
      figures.robustFor = "";
      showError(e);
    });
  }
}

// ---- the exaggeration ---------------------------------------------------------------------
// The largest offered step under which the no-control cab travels at most SHARE of the stage
// (its box's `scale` px/m, the stage `height` px).
function autoExaggeration(scale, height) {
  const none = seriesOf("none");
  const travel = roofExcursion(none); // m
  if (!(travel > 0)) return 1;
  const want = (SHARE * height) / (scale * travel);
  return STEPS.filter((s) => s <= want).at(-1) ?? STEPS[0];
}
// The exaggeration last drawn (auto's value, or the presenter's).
let shownEx = 1;

function stepExaggeration(dir) {
  const cur = shownEx;
  const i = STEPS.findIndex((s) => s >= cur);
  const next = dir > 0 ? STEPS[Math.min(STEPS.length - 1, (STEPS[i] === cur ? i : i - 1) + 1)] : STEPS[Math.max(0, i - 1)];
  update({ presentEx: { auto: false, value: next } });
}

// ---- drawing ------------------------------------------------------------------------------
let lastText = "";
function writeText() {
  const scene = SCENES[state.scene];
  const said = scene.say();
  const text = JSON.stringify([state.scene, said]);
  if (text === lastText) return;
  lastText = text;
  $("p-step").textContent = `${state.scene + 1} / ${SCENES.length} · ${scene.name}`;
  $("p-title").textContent = said.title;
  const head = $("p-headline");
  head.replaceChildren();
  for (const line of said.lines) {
    const div = document.createElement("div");
    div.className = `p-line ${line.mode}`;
    const who = document.createElement("span");
    who.className = "who";
    who.textContent = names()[line.mode];
    div.append(who);
    for (const c of line.cells) {
      const num = document.createElement("span");
      num.className = "num" + (c.bad ? " invalid" : c.change > 0 ? " worse" : c.change < 0 ? " better" : "");
      num.textContent = c.num;
      const what = document.createElement("span");
      what.className = "what";
      what.textContent = c.what;
      div.append(num, what);
    }
    if (line.warn?.length) {
      const w = document.createElement("span");
      w.className = "p-invalid";
      w.textContent = line.kinds?.includes("limit_cycle") ? "⚠ not a result: past the stability limit" : "⚠ not a result: near the stability limit";
      w.title = line.warn.join("; ");
      div.append(w);
    }
    head.append(div);
  }
  $("p-notes").replaceChildren(...said.notes.map((n) => Object.assign(document.createElement("p"), { textContent: n })));
  $("p-dots").textContent = SCENES.map((_, i) => (i === state.scene ? "●" : "○")).join(" ");
}

// Where each machine of the stage goes (device px): its box and its meter's.
function panels(c, modes) {
  const pad = 0.015 * c.width;
  const top = 0.1 * c.height; // room for the HTML labels over the stage
  const half = c.width / 2;
  // One machine stands where the left one of two would (the same scale, so the same
  // exaggeration reads the same in every scene).
  return modes.map((mode, i) => {
    const x = i * half + (modes.length === 1 ? half / 2 : 0);
    const box = { x: x + pad, y: top, w: half - 2 * pad, h: c.height - top - pad };
    return { mode, machine: { ...box, w: box.w * 0.8 }, meter: { x: box.x + box.w * 0.82, y: box.y, w: box.w * 0.18, h: box.h } };
  });
}

// A vibration meter: the comfort bands on a log scale of a_w, the reading now (a black
// pointer) and the whole run's a_w (a white line).
function drawMeter(ctx, box, now, whole, dpr) {
  const lo = Math.log10(0.1), hi = Math.log10(4);
  const barW = Math.min(box.w * 0.3, 0.06 * box.h);
  const y0 = box.y + 0.04 * box.h, y1 = box.y + box.h * 0.86;
  const Y = (a) => y1 - ((Math.log10(Math.min(4, Math.max(0.1, a))) - lo) / (hi - lo)) * (y1 - y0);
  const bands = state.tables.comfortBands;
  bands.forEach((b, i) => {
    const from = Y(Math.max(0.1, b.from));
    const to = Y(bands[i + 1]?.from ?? 4);
    ctx.fillStyle = BAND_COLORS[i] ?? "#ef4444";
    ctx.fillRect(box.x, to, barW, from - to);
  });
  ctx.strokeStyle = "#475569";
  ctx.lineWidth = Math.max(1, dpr);
  ctx.strokeRect(box.x, y0, barW, y1 - y0);
  // Band names beside the bar, as large as fits.
  const size = Math.max(9 * dpr, Math.min(0.045 * box.h, (box.w - barW) / 9));
  ctx.font = `${Math.round(size)}px system-ui, sans-serif`;
  ctx.fillStyle = "#334155";
  ctx.textBaseline = "middle";
  bands.forEach((b, i) => {
    const mid = (Y(Math.max(0.1, b.from)) + Y(bands[i + 1]?.from ?? 4)) / 2;
    ctx.fillText(b.short, box.x + barW + 0.12 * size, mid);
  });
  if (Number.isFinite(whole)) {
    ctx.strokeStyle = "#ffffff";
    ctx.lineWidth = 3 * dpr;
    ctx.beginPath();
    ctx.moveTo(box.x - 2 * dpr, Y(whole));
    ctx.lineTo(box.x + barW + 2 * dpr, Y(whole));
    ctx.stroke();
  }
  if (Number.isFinite(now)) {
    const y = Y(now);
    ctx.fillStyle = "#000000";
    ctx.fillRect(box.x - 0.15 * barW, y - 1.5 * dpr, barW * 1.3, 3 * dpr);
    ctx.beginPath();
    ctx.moveTo(box.x - 0.15 * barW, y);
    ctx.lineTo(box.x - 0.6 * barW, y - 0.35 * barW);
    ctx.lineTo(box.x - 0.6 * barW, y + 0.35 * barW);
    ctx.closePath();
    ctx.fill();
  }
  ctx.fillStyle = "#334155";
  ctx.textBaseline = "top";
  ctx.fillText(`a_w (${state.tables.metricDefs.iso_aw.display_unit})`, box.x, y1 + 0.3 * size);
  ctx.textBaseline = "alphabetic";
}

// The cab roof's path over the last TRAIL_S seconds, where the ground carries it: the roof
// rides on while its track stays behind at the travel speed. Dashed: the static roof height.
function drawTrail(ctx, s, t, at, color, ex, dpr) {
  const sc = state.scenario;
  const speed = Math.max(0.1, sc.road.speed);
  const cab = sc.vehicle.cab_point;
  const X = (x) => at.ox + x * at.scale;
  const Y = (y) => at.ground - y * at.scale;
  const y0 = roofTop(s, 0, ex);
  ctx.save();
  ctx.strokeStyle = "#64748b";
  ctx.lineWidth = Math.max(1, dpr);
  ctx.setLineDash([6 * dpr, 5 * dpr]);
  ctx.beginPath();
  ctx.moveTo(X(at.xFrom), Y(y0));
  ctx.lineTo(X(cab[0] + 0.7), Y(y0));
  ctx.stroke();
  ctx.setLineDash([]);
  // A tint of the machine's colour, halfway to white: the trail reads as the machine's, and
  // is never mistaken for the machine itself.
  ctx.strokeStyle = tint(color, 0.5);
  ctx.lineWidth = Math.max(2, 0.06 * at.scale);
  ctx.lineJoin = "round";
  ctx.beginPath();
  const dt = sc.sim.output_dt * 2;
  let first = true;
  for (let tt = t; tt >= Math.max(0, t - TRAIL_S); tt -= dt) {
    const x = cab[0] - 0.62 - speed * (t - tt);
    if (x < at.xFrom) break;
    const p = [X(x), Y(roofTop(s, tt, ex))];
    if (first) ctx.moveTo(...p);
    else ctx.lineTo(...p);
    first = false;
  }
  ctx.stroke();
  ctx.restore();
}

// `hex` (#rrggbb) mixed with white, `f` of the way.
function tint(hex, f) {
  const c = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
  return `rgb(${c.map((v) => Math.round(v + (255 - v) * f)).join(", ")})`;
}

export function drawPresent() {
  if (!state.present || !state.last) return;
  refreshFigures();
  writeText();
  const scene = SCENES[state.scene];
  const { colors } = state.tables;
  const t = clockOf();
  const c = $("p-stage");
  const dpr = sizeCanvas(c);
  const ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  const shown = scene.stage.filter((m) => metricsOf(m));
  const layout = panels(c, scene.stage);
  const ex = state.presentEx.auto ? (metricsOf("none") ? autoExaggeration(fit(layout[0].machine).scale, c.height) : shownEx) : state.presentEx.value;
  shownEx = ex;
  const tags = [];
  for (const { mode, machine, meter } of layout) {
    if (!shown.includes(mode)) continue;
    const s = seriesOf(mode);
    const at = fit(machine);
    drawMachine(ctx, s, t, at, colors[mode], { ex });
    drawTrail(ctx, s, t, at, colors[mode], ex, dpr);
    const aw = runningAwOf(mode);
    const now = aw.length ? aw[Math.min(aw.length - 1, Math.round(t / state.scenario.sim.output_dt))] : NaN;
    drawMeter(ctx, meter, now, metricsOf(mode).iso_aw, dpr);
    tags.push({ mode, left: machine.x / c.width, now });
  }
  const labels = $("p-tags");
  if (labels.children.length !== tags.length) labels.replaceChildren(...tags.map(() => {
    const d = document.createElement("div");
    d.className = "p-tag";
    d.innerHTML = `<span class="who"></span> <span class="meter"></span>`;
    return d;
  }));
  tags.forEach((tag, i) => {
    const d = labels.children[i];
    d.style.left = `${(100 * tag.left).toFixed(2)}%`;
    d.className = `p-tag ${tag.mode}`;
    d.querySelector(".who").textContent = names()[tag.mode];
    d.querySelector(".meter").textContent = Number.isFinite(tag.now) ? `a_w now ${shownMetric("iso_aw", tag.now, 2)} · ${comfort(tag.now)}` : "";
  });
  $("p-clock").textContent = `t = ${t.toFixed(2)} s`;
  $("p-speed").textContent = `${state.demo.speed}× speed`;
  $("p-ex").textContent = `motions ×${ex}${state.presentEx.auto ? ` (auto: the uncontrolled cab travels ${Math.round(SHARE * 100)} % of the picture)` : ""}, both machines`;
  $("p-auto").textContent = state.autoAdvance ? "scenes advance by themselves (T)" : "";
  const scrub = $("p-scrub");
  scrub.max = state.scenario.sim.duration;
  scrub.value = t;
  scrub.setAttribute("aria-valuetext", `${t.toFixed(1)} seconds`);
  // The chart below: cab acceleration with the cursor, or the study's box plots.
  const strip = $("p-strip");
  const zoom = Math.max(1, window.innerHeight / 540);
  try {
    if (scene.strip === "robust") {
      const sd = sizeCanvas(strip);
      const sctx = strip.getContext("2d");
      if (figures.robust) drawRobust(strip.id, JSON.stringify(figures.robust), "cabin_acc_rms,pressure_load_rms,iso_aw", sd * zoom * 0.8);
      else {
        sctx.clearRect(0, 0, strip.width, strip.height);
        sctx.fillStyle = "#475569";
        sctx.font = `${Math.round(0.12 * strip.height)}px system-ui, sans-serif`;
        sctx.fillText(`Drawing machines… ${figures.robustProgress}`, 0.05 * strip.width, 0.5 * strip.height);
      }
    } else {
      drawChart(strip, "cabin", scene.strip.filter((m) => metricsOf(m)), t, zoom, true);
    }
  } catch (e) {
    showError(e);
  }
}

// ---- entering, leaving, the presenter's keys ---------------------------------------------
function goto(scene) {
  const s = Math.min(SCENES.length - 1, Math.max(0, scene));
  if (s === state.scene) return;
  update({ scene: s });
  seek(0);
}

// Enter the presentation at its first scene and t = 0 (from a click or a key: full screen
// needs a user gesture), or leave it.
export async function togglePresent() {
  const on = !state.present;
  if (on) {
    update({ present: true, scene: 0, cursor: 0 });
    $("present-view").focus();
  } else {
    leave();
  }
  try {
    if (on && !document.fullscreenElement) await document.documentElement.requestFullscreen();
    if (!on && document.fullscreenElement) await document.exitFullscreen();
  } catch (_) { /* full screen refused: the layout still fills the window */ }
  if (on && state.present) play(true);
}

function leave() {
  update({ present: false });
  play(false);
}

// The keys, as a clicker and a keyboard send them.
const KEYS = {
  next: [" ", "PageDown", "ArrowRight", "ArrowDown"],
  previous: ["PageUp", "ArrowLeft", "ArrowUp", "Backspace"],
};
function onKey(ev) {
  if (!state.present || ev.ctrlKey || ev.metaKey || ev.altKey) return;
  // A focused slider or list keeps its own keys, but for Esc and a clicker's (PageUp,
  // PageDown, Space): those always move the story.
  const clicker = ["Escape", "PageUp", "PageDown", " "].includes(ev.key);
  if (!clicker && ev.target instanceof HTMLElement && ev.target.matches("input, select, textarea")) return;
  const k = ev.key;
  let handled = true;
  if (k === "Escape") {
    leave();
    if (document.fullscreenElement) document.exitFullscreen().catch(() => {});
  } else if (KEYS.next.includes(k)) goto(state.scene + 1);
  else if (KEYS.previous.includes(k)) goto(state.scene - 1);
  else if (k === "p" || k === "P" || k === "k" || k === "K") play(!state.playing);
  else if (k === "Home") seek(0);
  else if (k === "End") goto(SCENES.length - 1);
  else if (k === "+" || k === "=") stepExaggeration(1);
  else if (k === "-" || k === "_") stepExaggeration(-1);
  else if (k === "0" || k === "a" || k === "A") update({ presentEx: { ...state.presentEx, auto: true } });
  else if (k === ",") seek(clockOf() - 0.5);
  else if (k === ".") seek(clockOf() + 0.5);
  else if (k === "[" || k === "]") {
    const i = SPEEDS.indexOf(state.demo.speed);
    setSpeed(SPEEDS[Math.min(SPEEDS.length - 1, Math.max(0, (i < 0 ? 2 : i) + (k === "]" ? 1 : -1)))]);
  } else if (k === "t" || k === "T") update({ autoAdvance: !state.autoAdvance });
  else if (/^[1-9]$/.test(k) && Number(k) <= SCENES.length) goto(Number(k) - 1);
  else handled = false;
  if (handled) ev.preventDefault();
}

export function wirePresent() {
  $("present").addEventListener("click", togglePresent);
  $("p-exit").addEventListener("click", togglePresent);
  const button = (id, f) => $(id).addEventListener("click", () => {
    f();
    $("present-view").focus(); // Space on a focused button would press it as well
  });
  button("p-play", () => play(!state.playing));
  button("p-prev", () => goto(state.scene - 1));
  button("p-next", () => goto(state.scene + 1));
  button("p-more", () => stepExaggeration(1));
  button("p-less", () => stepExaggeration(-1));
  $("p-scrub").addEventListener("input", () => seek(Number($("p-scrub").value)));
  document.addEventListener("keydown", onKey);
  // Esc (or the browser) leaving full screen ends the presentation: one source of truth.
  document.addEventListener("fullscreenchange", () => {
    if (!document.fullscreenElement && state.present) leave();
  });
  // Scenes advance by themselves at the end of a loop when asked (T).
  onLoop(() => {
    if (state.autoAdvance) update({ scene: (state.scene + 1) % SCENES.length });
  });
}

export function syncPresentPlayer() {
  $("p-play").textContent = state.playing ? "❚❚ Pause" : "▶ Play";
  $("p-play").setAttribute("aria-label", state.playing ? "Pause (P)" : "Play (P)");
}
