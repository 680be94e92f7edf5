// The status bar: what the page is doing, or what went wrong.
const bar = () => document.getElementById("status");

export function setStatus(text, error = false) {
  bar().textContent = text;
  bar().classList.toggle("error", error);
}

// The model's errors are Errors with `kind` and, for a scenario, `errors: [{path, rule}]`.
export function showError(e) {
  let text = String(e?.message ?? e);
  if (e?.kind === "invalid_scenario" && e.errors?.length) {
    text = "Invalid value: " + e.errors.map((x) => `${x.path} ${x.rule}`).join("; ");
  }
  setStatus(text, true);
}
