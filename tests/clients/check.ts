// What a TypeScript harness writes against the types openapi-typescript generates from the served
// document (`api.d.ts` beside this file, written by the API test
// `typescript_types_generated_from_the_document_check_under_strict`), checked with `tsc --strict`.
// Requests give only what they mean (the server fills in the defaults); responses are typed to
// the metric.
import type { components, paths } from "./api";

type Schemas = components["schemas"];
type Json<P extends keyof paths, M extends keyof paths[P]> = paths[P][M] extends {
  responses: { 200: { content: { "application/json": infer T } } };
}
  ? T
  : never;

export const run: Schemas["RunRequest"] = { preset: "case1", modes: ["none", "arc", "prc"], series: false };
export const inline: Schemas["RunRequest"] = { scenario: { sim: { duration: 5 } }, set: { "arc.kp": 40 } };
export const sweep: Schemas["BatchRequest"] = {
  preset: "case1",
  sweep: [{ path: "arc.kp", range: { start: 20, stop: 80, steps: 4 } }],
  modes: ["arc"],
};
export const created: Schemas["CreateScenario"] = { name: "rough yard", scenario: { road: { speed: 3 } } };
export const tuning: Schemas["TuningRequest"] = { tunables: [{ path: "arc.filter_gain" }] };

export function arcCabRms(r: Json<"/api/runs", "post">): number | undefined {
  return r.results["arc"]?.metrics.cabin_acc_rms;
}
export function firstRow(b: Json<"/api/batches/{id}", "get">): number | undefined {
  const row = b.rows?.[0];
  const kp: unknown = row?.overrides["arc.kp"];
  return typeof kp === "number" ? row?.metrics?.cabin_acc_rms : undefined;
}
export function front(t: Json<"/api/tunings/{id}", "get">): number[][] {
  return (t.result?.front ?? []).map((p) => p.values);
}
export function estimates(c: Json<"/api/calibrations/{id}", "get">): string[] {
  return (c.result?.estimates ?? []).map((e) => `${e.path} = ${e.value} ± ${e.std_error ?? "?"}`);
}
export function stale(p: Schemas["Problem"]): number | undefined {
  return p.status === 409 ? (p.latest_revision ?? undefined) : undefined;
}
