// The status bar: what the page is doing, or what went wrong.
const bar = () => document.getElementById("status");

// The bar is seen, not spoken; what is worth hearing (an error, a saved scenario, a loaded
// variant) is also said in the page's one polite live region. `quiet`: shown only (the
// timings of every redraw would be read out on each slider step).
export function setStatus(text, error = false, { quiet = false } = {}) {
  bar().textContent = text;
  bar().classList.toggle("error", error);
  // An error ends the loading skeleton (index.html): no figures are coming.
  if (error) endLoading();
  if (!quiet) announce(text);
}

// The skeleton (skeleton cards, shimmering chart frames: index.html, style.css) gives way to
// the first results, or to an error.
export function endLoading() {
  document.body.classList.remove("loading");
  document.getElementById("cards")?.setAttribute("aria-busy", "false");
}

// Say `text` in the live region (screen readers read it when they are idle).
export function announce(text) {
  const live = document.getElementById("announce");
  if (live) live.textContent = text;
}

// The model's errors are Errors with `kind` and, for a scenario, `errors: [{path, rule}]`.
export function showError(e) {
  let text = String(e?.message ?? e);
  if (e?.kind === "invalid_scenario" && e.errors?.length) {
    text = "Invalid value: " + e.errors.map((x) => `${x.path} ${x.rule}`).join("; ");
  }
  setStatus(text, true);
}

// The scenario's implausible values (the core's plausibility table: accepted, most likely a
// unit slip), listed under the status bar; said once when the list changes.
let shownWarnings = "";
export function setWarnings(list) {
  const box = document.getElementById("warnings");
  if (!box) return;
  const text = list.map((w) => `${w.path} = ${w.value}: ${w.rule}`).join("\n");
  if (text === shownWarnings) return;
  shownWarnings = text;
  box.replaceChildren(
    ...list.map((w) => {
      const li = document.createElement("li");
      const b = document.createElement("b");
      b.textContent = `${w.path} = ${w.value}`;
      li.append(b, ` ${w.rule}`);
      return li;
    }),
  );
  box.parentElement.hidden = list.length === 0;
  if (list.length) announce(`Check: ${list.map((w) => `${w.path} = ${w.value} is implausible`).join("; ")}`);
}
