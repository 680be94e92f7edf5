// Saved scenarios on the server (`ridelab serve`): save as new, save a revision, open one (its
// latest or a given revision), and the JSON API helper every server call goes through.
import { state, update } from "./state.js";
import { clone } from "./format.js";
import { setStatus } from "./status.js";
import { syncControls } from "./controls.js";

const $ = (id) => document.getElementById(id);

// A JSON API call; a problem+json answer becomes an Error naming each field and rule.
export async function api(method, path, body) {
  let resp;
  try {
    resp = await fetch("/api" + path, {
      method,
      headers: body ? { "content-type": "application/json" } : {},
      body: body ? JSON.stringify(body) : undefined,
    });
  } catch (_) {
    throw new Error("Server unreachable: saving, opening and sweeps need `ridelab serve` (cargo xtask serve).");
  }
  const text = await resp.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (_) { data = text; }
  if (!resp.ok) {
    const detail = data?.errors?.length ? data.errors.map((e) => `${e.path} ${e.rule}`).join("; ") : data?.detail ?? resp.statusText;
    throw new Error(`${resp.status}: ${detail}`);
  }
  return data;
}

export async function refreshSaved(selectId) {
  try {
    const page = await api("GET", "/scenarios?limit=500");
    const sel = $("saved");
    sel.replaceChildren(new Option(page.items.length ? "–" : "(none saved yet)", ""));
    for (const it of page.items) sel.append(new Option(`${it.name} (rev ${it.revision})`, it.id));
    if (selectId) sel.value = String(selectId);
  } catch (e) {
    $("saved-info").textContent = e.message;
  }
}

export async function openSaved(id, revision) {
  const newest = await api("GET", `/scenarios/${id}`);
  const rev = revision ? await api("GET", `/scenarios/${id}/revisions/${revision}`) : newest;
  // The newest 100 revisions (the list is paged, oldest first).
  const list = await api("GET", `/scenarios/${id}/revisions?after=${Math.max(0, newest.revision - 100)}&limit=100`);
  const sel = $("revisions");
  sel.replaceChildren(new Option("latest", ""));
  for (const r of list.items) sel.append(new Option(`rev ${r.revision} · ${r.created_at.slice(0, 19).replace("T", " ")}`, r.revision));
  sel.value = revision ? String(revision) : "";
  $("save-name").value = rev.name;
  $("save-rev").disabled = false;
  $("saved-info").textContent = `Opened “${rev.name}” revision ${rev.revision} (model ${rev.model_version}).`;
  // The stored scenario becomes what "reset" returns to; the preset selector says what the
  // scenario is based on.
  const base = state.preset.base ?? state.preset.name;
  const preset = { name: base, base, description: `Saved scenario “${rev.name}” (based on ${base})`, scenario: rev.scenario, thesis: state.preset.thesis };
  // `revision`: the newest (what a new revision is saved against); `at`: the one opened.
  update({ opened: { id, revision: newest.revision, at: rev.revision, name: rev.name }, preset, scenario: clone(rev.scenario) });
  syncControls();
}

export function wireSaved() {
  $("save-new").addEventListener("click", async () => {
    const name = $("save-name").value.trim() || `${state.preset.name} tuning`;
    try {
      const s = await api("POST", "/scenarios", { name, description: `from preset ${state.preset.base ?? state.preset.name}`, scenario: state.scenario });
      await refreshSaved(s.id);
      await openSaved(s.id);
      setStatus(`Saved “${name}” as scenario ${s.id}, revision 1.`);
    } catch (e) { setStatus(e.message, true); }
  });
  $("save-rev").addEventListener("click", async () => {
    if (!state.opened) return;
    try {
      const s = await api("PUT", `/scenarios/${state.opened.id}`, { revision: state.opened.revision, name: $("save-name").value.trim() || state.opened.name, scenario: state.scenario });
      await refreshSaved(s.id);
      await openSaved(s.id);
      setStatus(`Saved revision ${s.revision} of “${s.name}”.`);
    } catch (e) { setStatus(e.message, true); }
  });
  $("saved").addEventListener("change", async () => {
    const id = $("saved").value;
    if (!id) return;
    try { await openSaved(Number(id)); } catch (e) { setStatus(e.message, true); }
  });
  $("revisions").addEventListener("change", async () => {
    if (!state.opened) return;
    const r = $("revisions").value;
    try { await openSaved(state.opened.id, r ? Number(r) : undefined); } catch (e) { setStatus(e.message, true); }
  });
  // The list's first fill (awaited by whoever selects in it next).
  return refreshSaved();
}
