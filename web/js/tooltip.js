// The hover tooltip of the Design view's charts (sweep points, heatmap cells, front points):
// one element, placed beside the pointer, its lines the values under it.
const tip = () => document.getElementById("tooltip");

export function showTip(ev, lines) {
  const el = tip();
  if (!el) return;
  el.replaceChildren(...lines.map((l) => Object.assign(document.createElement("div"), { textContent: l })));
  el.hidden = false;
  // Beside the pointer, kept inside the window.
  const pad = 14;
  const { innerWidth: w, innerHeight: h } = window;
  const box = el.getBoundingClientRect();
  const x = ev.clientX + pad + box.width > w ? ev.clientX - pad - box.width : ev.clientX + pad;
  const y = ev.clientY + pad + box.height > h ? ev.clientY - pad - box.height : ev.clientY + pad;
  el.style.left = `${Math.max(0, x)}px`;
  el.style.top = `${Math.max(0, y)}px`;
}

export function hideTip() {
  const el = tip();
  if (el) el.hidden = true;
}

// Where a pointer event falls on a chart the core drew (its `plot` rectangle in device px and
// its axes' ranges): the fractions along x and y (0..1 inside the plot), or null outside.
export function plotFraction(ev, drawn) {
  const c = ev.currentTarget;
  const r = c.getBoundingClientRect();
  const [left, top, right, bottom] = drawn.plot;
  const kx = c.width / r.width, ky = c.height / r.height;
  const cx = (ev.clientX - r.left) * kx, cy = (ev.clientY - r.top) * ky;
  if (cx < left || cx > right || cy < top || cy > bottom) return null;
  return { fx: (cx - left) / (right - left), fy: (bottom - cy) / (bottom - top), cx, cy, kx, ky };
}
