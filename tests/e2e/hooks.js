// What the end-to-end tests add to the page they serve (never shipped): the errors the page
// meets, and each update's latency from the page's User Timing measures.
window.__errors = [];
window.addEventListener("error", (e) => window.__errors.push(String(e.message) + (e.error?.stack ? "\n" + e.error.stack : "")));
window.addEventListener("unhandledrejection", (e) => window.__errors.push(String(e.reason) + (e.reason?.stack ? "\n" + e.reason.stack : "")));
const consoleError = console.error.bind(console);
console.error = (...a) => { window.__errors.push(a.map(String).join(" ")); consoleError(...a); };
Object.defineProperty(window, "__latency", {
  configurable: true,
  get: () => performance.getEntriesByName("ridelab:update").map((e) => ({ total: e.duration, ...e.detail })),
  // An older build (a benchmark's baseline) sets its own array: let it.
  set(v) { Object.defineProperty(window, "__latency", { value: v, writable: true, configurable: true }); },
});
// What the page hands the browser to download (the exports), newest last, never saved.
window.__downloads = [];
URL.createObjectURL = ((make) => (blob) => {
  window.__downloads.push(blob);
  return make(blob);
})(URL.createObjectURL.bind(URL));
HTMLAnchorElement.prototype.click = ((click) => function () {
  if (this.download) return;
  return click.call(this);
})(HTMLAnchorElement.prototype.click);
