// Pure helpers: number formatting, slider mapping, dotted paths, the share link's encoding,
// sweep axes. No DOM, no model: unit-tested with node's test runner (web/test/).

// A change against no control, signed, one decimal: "+3.2 %", "−25.7 %". `null` when there is
// none or when the baseline is too small for a percentage to mean anything (noise on a flat
// road): the card shows "–" then.
export function pct(change, baseline, floor) {
  if (change === undefined || change === null || !Number.isFinite(change)) return null;
  if (baseline !== undefined && floor !== undefined && Math.abs(baseline) < floor) return null;
  const s = change > 0 ? "+" : change < 0 ? "−" : "±";
  return `${s}${Math.abs(change).toFixed(1)} %`;
}

// Sliders move the shown value (stored × scale), or its log10 for a log slider.
export function toSlider(def, stored) {
  const shown = stored * (def.scale ?? 1);
  return def.log ? Math.log10(shown) : shown;
}
export function fromSlider(def, sliderValue) {
  const shown = def.log ? 10 ** sliderValue : sliderValue;
  return shown / (def.scale ?? 1);
}

export function get(obj, path) {
  return path.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj);
}
export function set(obj, path, value) {
  const keys = path.split(".");
  const lastKey = keys.pop();
  const target = keys.reduce((o, k) => o[k], obj);
  target[lastKey] = value;
}
export const clone = (o) => JSON.parse(JSON.stringify(o));

// The share link: {preset, scenario, view, modes} as URL-safe base64 of its JSON (UTF-8).
export function encodeShare(obj) {
  const bytes = new TextEncoder().encode(JSON.stringify(obj));
  let bin = "";
  for (const b of bytes) bin += String.fromCharCode(b);
  return btoa(bin).replaceAll("+", "-").replaceAll("/", "_").replaceAll("=", "");
}
// The object back, or null if the text is not a share link's.
export function decodeShare(text) {
  try {
    const b64 = text.replaceAll("-", "+").replaceAll("_", "/");
    const bin = atob(b64 + "===".slice((b64.length + 3) % 4));
    const obj = JSON.parse(new TextDecoder().decode(Uint8Array.from(bin, (c) => c.charCodeAt(0))));
    return obj && typeof obj === "object" ? obj : null;
  } catch (_) {
    return null;
  }
}

// Time at a pointer: the plot's rectangle (device px) and time range from the core's `draw`,
// the pointer's x in CSS px from the canvas's left edge, the device pixel ratio. Clamped to the
// plot unless `clamp` is false (a drag may leave it).
export function timeAt(drawn, xCss, dpr, clamp = true) {
  const [left, , right] = drawn.plot;
  const [t0, t1] = drawn.t_range;
  const f = (xCss * dpr - left) / Math.max(1, right - left);
  return t0 + (clamp ? Math.min(1, Math.max(0, f)) : f) * (t1 - t0);
}

// A number typed into a field: a decimal point or comma, a typographic minus, an exponent
// ("1.5e-7"); null when it is not one whole finite number.
export function parseTyped(text) {
  const t = String(text).trim().replaceAll("−", "-").replace(",", ".");
  if (!/^[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$/i.test(t)) return null;
  const v = Number(t);
  return Number.isFinite(v) ? v : null;
}
