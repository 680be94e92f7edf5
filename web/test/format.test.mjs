// Unit tests of the page's pure helpers (no browser): `node --test web/test/`, run by
// `cargo xtask test`.
import { test } from "node:test";
import assert from "node:assert/strict";
import { pct, toSlider, fromSlider, get, set, encodeShare, decodeShare, timeAt } from "../js/format.js";

test("a change reads with its sign, and not at all over a baseline that reads as zero", () => {
  assert.equal(pct(-25.73, 1.058, 1e-3), "−25.7 %");
  assert.equal(pct(3.25, 1.0, 1e-3), "+3.3 %");
  assert.equal(pct(0, 1.0, 1e-3), "±0.0 %");
  assert.equal(pct(-90, 2e-7, 1e-3), null, "noise on the flat road is no −90 %");
  assert.equal(pct(undefined), null);
  assert.equal(pct(-12.5), "−12.5 %", "without a baseline the change is shown");
});

test("sliders map shown values (log or linear, scaled) both ways", () => {
  const speed = { scale: 3.6, log: false };
  assert.ok(Math.abs(toSlider(speed, 7 / 3.6) - 7) < 1e-12);
  assert.ok(Math.abs(fromSlider(speed, 7) - 7 / 3.6) < 1e-15);
  const gain = { scale: 1, log: true };
  assert.ok(Math.abs(toSlider(gain, 1e-7) + 7) < 1e-12);
  assert.ok(Math.abs(fromSlider(gain, -7.1) / 7.943282347242815e-8 - 1) < 1e-12);
});

test("dotted paths read and write nested fields", () => {
  const s = { road: { front: { kind: "bump", height: 0.025 } } };
  assert.equal(get(s, "road.front.height"), 0.025);
  assert.equal(get(s, "road.rear.height"), undefined);
  set(s, "road.front.height", 0.05);
  assert.equal(s.road.front.height, 0.05);
});

test("a share link round-trips the state, UTF-8 included, and refuses garbage", () => {
  const obj = { preset: "case1", scenario: { arc: { filter_gain: 7.9e-8 } }, view: "demo", modes: ["none", "arc"], note: "Δp · τ ü" };
  const text = encodeShare(obj);
  assert.match(text, /^[A-Za-z0-9_-]+$/, "URL-safe");
  assert.deepEqual(decodeShare(text), obj);
  assert.equal(decodeShare("!!not-base64!!"), null);
  assert.equal(decodeShare(encodeShare(42)), null, "a share is an object");
  // Links made by the page before (btoa of the UTF-8 bytes) still open.
  const old = Buffer.from(JSON.stringify({ preset: "case2" })).toString("base64").replaceAll("=", "");
  assert.deepEqual(decodeShare(old), { preset: "case2" });
});

test("a pointer maps to time through the plot rectangle the core drew", () => {
  const drawn = { plot: [124, 20, 1760, 400], t_range: [0, 10] };
  assert.equal(timeAt(drawn, 62, 2), 0, "the plot's left edge");
  assert.equal(timeAt(drawn, 880, 2), 10, "the right edge");
  assert.equal(timeAt(drawn, (124 + 818) / 2, 2), 5);
  assert.equal(timeAt(drawn, 5000, 2), 10, "clamped");
});
