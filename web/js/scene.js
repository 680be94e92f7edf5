// The animated side view of the loader, drawn from the scenario's geometry: rear frame with
// engine and counterweight, the cab around the cab point, the articulation, the front frame
// carrying the boom pivot D, boom and Z-bar linkage to the bucket at the payload point, lift
// cylinder between its pins, tires of the scenario's free radius at A and B. Motions are
// exaggerated about the static pose the run starts from (pitch, heave and boom angle minus
// their values at t = 0, times the factor; the road's height likewise), and everything is
// clipped to the ground's surface: a tire deflects into the road, never through it.
import { state } from "./state.js";

// A mode's series for the animation, read from the session once per summary.
const cache = {};
export function seriesOf(mode) {
  const c = cache[mode];
  if (c && c.summary === state.last) return c;
  const g = (n) => state.session.series(mode, n);
  cache[mode] = { summary: state.last, t: g("t"), pitch: g("pitch"), heave: g("heave"), boom: g("boom_angle"), front: g("road_front"), cab: g("cabin_acc") };
  return cache[mode];
}

// A mode's vibration meter reading over its run (the 1-s running a_w, m/s²), from the core once
// per summary.
export function runningAwOf(mode) {
  const s = seriesOf(mode);
  s.aw ??= state.session.runningAw(mode);
  return s.aw;
}

export function sample(arr, t, dt) {
  if (!arr.length) return 0;
  const x = t / dt;
  const i = Math.max(0, Math.min(arr.length - 2, Math.floor(x)));
  const f = Math.min(1, Math.max(0, x - i));
  return arr[i] * (1 - f) + (arr[i + 1] ?? arr[i]) * f;
}

// Metres shown: from behind the counterweight to ahead of the bucket, and up to the cab roof.
const X_MIN = -2.2, X_MAX = 6.4, HEIGHT = 4.2;

// Where a machine goes in a box (device px): scale (px per m), origin x, ground y.
export function fit(box) {
  const scale = Math.min(box.w / (X_MAX - X_MIN), (box.h * 0.8) / HEIGHT);
  const used = scale * (X_MAX - X_MIN);
  const ox = box.x + (box.w - used) / 2 - X_MIN * scale;
  // The road spans the whole box: its ends in metres.
  return { scale, ox, ground: box.y + box.h * 0.9, xFrom: (box.x - ox) / scale, xTo: (box.x + box.w - ox) / scale };
}

function poly(ctx, pts, X, Y) {
  ctx.beginPath();
  pts.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
  ctx.closePath();
}

// An open line through the points (world m), in a colour and a width (m, scaled to px).
function line(ctx, pts, X, Y, color, width) {
  ctx.strokeStyle = color;
  ctx.lineWidth = width;
  ctx.beginPath();
  pts.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
  ctx.stroke();
}

// The machine's pose at time t, its vertical motions exaggerated `ex` times about the static
// pose: maps from the chassis's and the implement's points (m, static frame) to the world.
export function pose(s, t, ex) {
  const v = state.scenario.vehicle;
  const dt = state.scenario.sim.output_dt;
  const deg = Math.PI / 180;
  const pitch = ((s.pitch[0] ?? 0) + ex * (sample(s.pitch, t, dt) - (s.pitch[0] ?? 0))) * deg;
  const heave = ex * (sample(s.heave, t, dt) - (s.heave[0] ?? 0));
  const dBoom = ex * (sample(s.boom, t, dt) - (s.boom[0] ?? 0)) * deg;
  const H = v.chassis_cog, D = v.boom_pivot;
  const rot = (p, c, a) => {
    const dx = p[0] - c[0], dy = p[1] - c[1];
    return [c[0] + Math.cos(a) * dx - Math.sin(a) * dy, c[1] + Math.sin(a) * dx + Math.cos(a) * dy];
  };
  const chassis = (p) => { const q = rot(p, H, pitch); return [q[0], q[1] + heave]; };
  const Dw = chassis(D);
  const impl = (p) => { const q = rot(p, D, pitch + dBoom); return [q[0] - D[0] + Dw[0], q[1] - D[1] + Dw[1]]; };
  return { chassis, impl, Dw };
}

// The cab roof's corners in the static frame (the machine's highest points).
const roofCorners = () => {
  const cab = state.scenario.vehicle.cab_point;
  return [[cab[0] - 0.62, cab[1] + 0.75], [cab[0] + 0.62, cab[1] + 0.75]];
};

// The cab roof's top at time t (m, world), motions exaggerated `ex` times.
export function roofTop(s, t, ex) {
  const { chassis } = pose(s, t, ex);
  return Math.max(...roofCorners().map((p) => chassis(p)[1]));
}

// How far the cab roof's top travels up and down over [t0, t1] (m, true size), sampled at the
// run's output steps.
export function roofExcursion(s, t0 = 0, t1 = Infinity) {
  const key = `${t0},${t1}`;
  s.travel ??= {};
  if (key in s.travel) return s.travel[key];
  const dt = state.scenario.sim.output_dt;
  let lo = Infinity, hi = -Infinity;
  for (let i = 0; i < s.t.length; i++) {
    if (s.t[i] < t0 || s.t[i] > t1) continue;
    const y = roofTop(s, i * dt, 1);
    lo = Math.min(lo, y);
    hi = Math.max(hi, y);
  }
  s.travel[key] = hi > lo ? hi - lo : 0;
  return s.travel[key];
}

// Draw one machine at time t in layout `at` ({scale, ox, ground}): filled in `color`, or with
// `outline` as its outline only (drawn over another machine, it stays visible); `road` draws
// its road too; `alpha` fades it.
export function drawMachine(ctx, s, t, at, color, { alpha = 1, ex = 1, road = true, outline = false } = {}) {
  const sc = state.scenario;
  const v = sc.vehicle;
  const dt = sc.sim.output_dt;
  const { chassis, impl, Dw } = pose(s, t, ex);
  const D = v.boom_pivot;
  const X = (p) => at.ox + p[0] * at.scale;
  const Y = (p) => at.ground - p[1] * at.scale;
  const A = v.front_axle, B = v.rear_axle, cab = v.cab_point, r = sc.tires.free_radius;
  const joint = (A[0] + B[0]) / 2;
  // The road under the machine: the front axle's input, ahead and behind in time.
  const speed = Math.max(0.1, sc.road.speed);
  const ground = [];
  const x0 = at.xFrom ?? X_MIN - 0.5, x1 = at.xTo ?? X_MAX + 0.5;
  for (let x = x0; x <= x1 + 0.04; x += 0.04) {
    const tt = t + (x - A[0]) / speed;
    ground.push([x, tt < 0 ? 0 : ex * sample(s.front, tt, dt)]);
  }
  ctx.save();
  ctx.globalAlpha = alpha;
  ctx.lineJoin = "round";
  ctx.lineCap = "round";
  if (road) {
    ctx.fillStyle = "#d6d3d1";
    ctx.beginPath();
    ground.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
    ctx.lineTo(X([x1, -2]), Y([0, -2]));
    ctx.lineTo(X([x0, -2]), Y([0, -2]));
    ctx.closePath();
    ctx.fill();
    line(ctx, ground, X, Y, "#57534e", Math.max(2, 0.04 * at.scale));
  }
  // Nothing below the road's surface.
  ctx.beginPath();
  ground.forEach((p, i) => (i ? ctx.lineTo(X(p), Y(p)) : ctx.moveTo(X(p), Y(p))));
  ctx.lineTo(X([x1, 12]), Y([0, 12]));
  ctx.lineTo(X([x0, 12]), Y([0, 12]));
  ctx.closePath();
  ctx.clip();
  // Rear frame: counterweight, engine hood, up to the articulation.
  const rear = [[B[0] - 1.55, 0.75], [joint, 0.75], [joint, 1.55], [cab[0] + 0.55, 1.6], [cab[0] - 0.75, 1.75],
    [B[0] - 1.2, 1.85], [B[0] - 1.6, 1.6]].map(chassis);
  const cabBox = [[cab[0] - 0.7, 1.6], [cab[0] + 0.55, 1.6], [cab[0] + 0.62, cab[1] + 0.75], [cab[0] - 0.62, cab[1] + 0.75]].map(chassis);
  const front = [[joint, 0.8], [A[0] + 0.55, 0.85], [A[0] + 0.55, 1.35], [D[0] + 0.25, D[1] - 0.25], [D[0] - 0.25, D[1] + 0.1], [joint + 0.2, 1.45]].map(chassis);
  const P = sc.payload.position;
  const hinge = impl([P[0] - 0.45, P[1] - 0.05]);
  const knee = impl([(D[0] + P[0]) / 2 + 0.2, (D[1] + P[1]) / 2 + 0.35]);
  const bucket = [[P[0] - 0.55, P[1] + 0.55], [P[0] + 0.45, P[1] + 0.35], [P[0] + 0.65, P[1] - 0.45], [P[0] - 0.25, P[1] - 0.5], [P[0] - 0.6, P[1] - 0.15]].map(impl);
  if (outline) {
    // The frames, cab, boom, bucket and tires as dashed strokes: another machine drawn under
    // it shows through.
    ctx.strokeStyle = color;
    ctx.lineWidth = Math.max(2, 0.045 * at.scale);
    ctx.setLineDash([0.16 * at.scale, 0.08 * at.scale]);
    for (const pts of [rear, cabBox, front, bucket]) {
      poly(ctx, pts, X, Y);
      ctx.stroke();
    }
    ctx.beginPath();
    ctx.moveTo(X(Dw), Y(Dw));
    ctx.lineTo(X(knee), Y(knee));
    ctx.lineTo(X(hinge), Y(hinge));
    ctx.stroke();
    for (const a of [A, B]) {
      const c = chassis(a);
      ctx.beginPath();
      ctx.arc(X(c), Y(c), r * at.scale, 0, 2 * Math.PI);
      ctx.stroke();
    }
    ctx.restore();
    return;
  }
  ctx.fillStyle = color;
  poly(ctx, rear, X, Y);
  ctx.fill();
  // Cab around the cab point: posts, roof and glass.
  poly(ctx, cabBox, X, Y);
  ctx.fill();
  const glass = [[cab[0] - 0.5, 1.95], [cab[0] + 0.42, 1.95], [cab[0] + 0.47, cab[1] + 0.6], [cab[0] - 0.46, cab[1] + 0.6]].map(chassis);
  ctx.fillStyle = "#e0f2fe";
  poly(ctx, glass, X, Y);
  ctx.fill();
  // Articulation joint and front frame with the tower carrying the boom pivot D.
  ctx.fillStyle = color;
  poly(ctx, front, X, Y);
  ctx.fill();
  const J = chassis([joint, 1.1]);
  ctx.fillStyle = "#1f2937";
  ctx.beginPath();
  ctx.arc(X(J), Y(J), 0.09 * at.scale, 0, 2 * Math.PI);
  ctx.fill();
  // Lift cylinder between its pins.
  const C = chassis(v.cylinder_chassis_pin), E = impl(v.cylinder_boom_pin);
  line(ctx, [C, E], X, Y, "#94a3b8", 0.13 * at.scale);
  // Boom: pivot D to the bucket hinge, near the payload point.
  line(ctx, [Dw, knee, hinge], X, Y, color, 0.26 * at.scale);
  // Z-bar: tilt cylinder from the tower to the bell crank on the boom, link to the bucket.
  const tower = chassis([D[0] + 0.1, D[1] + 0.55]);
  const crank = impl([(D[0] + P[0]) / 2 + 0.15, (D[1] + P[1]) / 2 + 0.85]);
  const link = impl([P[0] - 0.25, P[1] + 0.45]);
  line(ctx, [tower, crank, link], X, Y, "#475569", 0.08 * at.scale);
  // Bucket at the payload point, with the load when there is one.
  ctx.fillStyle = "#334155";
  poly(ctx, bucket, X, Y);
  ctx.fill();
  if (sc.payload.mass > 0) {
    const heap = [[P[0] - 0.45, P[1] + 0.35], [P[0] + 0.35, P[1] + 0.25], [P[0] - 0.05, P[1] + 0.75]].map(impl);
    ctx.fillStyle = "#a16207";
    poly(ctx, heap, X, Y);
    ctx.fill();
  }
  // Tires and rims.
  for (const a of [A, B]) {
    const c = chassis(a);
    ctx.fillStyle = "#111827";
    ctx.beginPath();
    ctx.arc(X(c), Y(c), r * at.scale, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillStyle = "#9ca3af";
    ctx.beginPath();
    ctx.arc(X(c), Y(c), 0.42 * r * at.scale, 0, 2 * Math.PI);
    ctx.fill();
  }
  ctx.restore();
}
