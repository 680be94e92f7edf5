// The charts' tick labels as the page's core writes them (the shipped WASM, loaded without a
// browser): `node --test web/test/`, run by `cargo xtask test` once web/pkg is built.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { initSync, tickLabels, spacedLabels, logTickLabels } from "../pkg/ridelab_browser.js";

initSync({ module: readFileSync(new URL("../pkg/ridelab_browser_bg.wasm", import.meta.url)) });

const labels = (lo, hi, max) => JSON.parse(tickLabels(lo, hi, max)).labels;

test("ticks step by 1, 2 or 5 and take their digits from the step", () => {
  // The road chart mixed "0.02, 0.015, 0.01"; the heatmap printed "-28.000".
  assert.deepEqual(labels(0.008, 0.021, 4), ["0.010", "0.015", "0.020"]);
  assert.deepEqual(labels(-28, 0, 8), ["−25", "−20", "−15", "−10", "−5", "0"]);
  assert.deepEqual(labels(-0.3, 0.3, 7), ["−0.3", "−0.2", "−0.1", "0", "0.1", "0.2", "0.3"]);
  assert.deepEqual(labels(0, 10, 6), ["0", "2", "4", "6", "8", "10"]);
  for (const [lo, hi, max] of [[0, 1, 11], [-300, 200, 8], [2.33, 20, 10], [0, 0.05, 6]]) {
    const a = JSON.parse(tickLabels(lo, hi, max));
    const m = a.step / 10 ** Math.floor(Math.log10(a.step));
    assert.ok([1, 2, 5].some((n) => Math.abs(m - n) < 1e-9), `step ${a.step}`);
    assert.ok(a.ticks.length >= 2 && a.ticks.length <= max, `${lo}..${hi}: ${a.labels}`);
    assert.ok(a.labels.every((l) => l.length <= 6), `${a.labels}`);
  }
});

test("very small and very large values read as a mantissa and a power of ten", () => {
  assert.deepEqual(labels(1e-7, 4e-7, 4), ["1×10⁻⁷", "2×10⁻⁷", "3×10⁻⁷", "4×10⁻⁷"]);
  assert.deepEqual(labels(0, 3e5, 4), ["0", "1×10⁵", "2×10⁵", "3×10⁵"]);
});

test("a constant range gets an axis whose ticks all read differently", () => {
  // The auto-tune front printed "-25.190" eight times while every point was equal.
  for (const c of [-25.19, 0, 1e-7]) {
    const a = JSON.parse(tickLabels(c, c, 8));
    assert.ok(a.hi > a.lo && a.labels.length >= 2, `${c}: ${a.labels}`);
    assert.equal(new Set(a.labels).size, a.labels.length, `${a.labels}`);
  }
});

test("decades read 1, 10, 100 (or 10 with its exponent), not 1.000 / 10.000", () => {
  assert.deepEqual(JSON.parse(logTickLabels(0.2, 500)).labels, ["1", "10", "100"]);
  assert.deepEqual(JSON.parse(logTickLabels(1e-7, 2e-5)).labels, ["10⁻⁷", "10⁻⁶", "10⁻⁵"]);
  assert.deepEqual(JSON.parse(logTickLabels(0.2, 30)).labels, ["0.2", "0.5", "1", "2", "5", "10", "20"]);
});

test("a sweep's own values are told apart", () => {
  // The heatmap's "20.000, 16.466, 12.932".
  assert.deepEqual(JSON.parse(spacedLabels(new Float64Array([20, 16.466, 12.932, 9.398]))), ["20.0", "16.5", "12.9", "9.4"]);
  assert.deepEqual(JSON.parse(spacedLabels(new Float64Array([1e-8, 1e-7, 1e-6]))), ["1.0×10⁻⁸", "1.0×10⁻⁷", "1.0×10⁻⁶"]);
});
