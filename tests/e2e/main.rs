//! Browser end-to-end tests: the real app (server + WASM + charts) in headless Chromium and
//! headless Firefox, driven through chromedriver and geckodriver with fantoccini. They need
//! Debian's chromium, chromium-driver and firefox-esr, geckodriver, and a built web/pkg, which
//! `cargo xtask test` provides; plain `cargo test` leaves them out (`#[ignore]`), the xtask
//! runs them with `--ignored`.

use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn output_dir() -> PathBuf {
    let d = root().join("target").join("test-output");
    std::fs::create_dir_all(&d).unwrap();
    d
}

struct Driver(Child);
impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

async fn start_app() -> String {
    // `RIDELAB_BENCH_WEB`: another build of the web app (for the benchmark's baseline, e.g. a
    // worktree's web/ after its `cargo xtask wasm`).
    let web = std::env::var_os("RIDELAB_BENCH_WEB").map_or_else(|| root().join("web"), PathBuf::from);
    assert!(web.join("pkg").join("ridelab_browser_bg.wasm").exists(), "web/pkg is not built: run `cargo xtask test`");
    let web = with_hooks(&web);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let state = ridelab_server::app::AppState::new(ridelab_server::db::Db::memory().unwrap(), Default::default());
    tokio::spawn(async move {
        let app = ridelab_server::app::app(state, Some(web));
        ridelab_server::serve::serve_on(listener, app, Default::default(), std::future::pending()).await.unwrap();
    });
    format!("http://{addr}")
}

/// A copy of the web app with the tests' hooks (`hooks.js`: the page's errors, its updates'
/// latency) run first in its page: the shipped page has none.
fn with_hooks(web: &std::path::Path) -> PathBuf {
    fn copy(from: &std::path::Path, to: &std::path::Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap().flatten() {
            let (src, dst) = (e.path(), to.join(e.file_name()));
            if src.is_dir() {
                copy(&src, &dst);
            } else {
                std::fs::copy(&src, &dst).unwrap();
            }
        }
    }
    // One copy a run, under the target folder (made again each run, never left in /tmp).
    static COPY: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    COPY.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("e2e-web");
        let _ = std::fs::remove_dir_all(&dir);
        copy(web, &dir);
        write_hooks(&dir);
        dir
    })
    .clone()
}

/// The hooks' script, run first in the copy's page.
fn write_hooks(dir: &std::path::Path) {
    let hooks = include_str!("hooks.js");
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    let at = index.find("</head>").expect("the page has a head");
    let index = format!("{}<script>\n{hooks}</script>\n{}", &index[..at], &index[at..]);
    std::fs::write(dir.join("index.html"), index).unwrap();
}

/// The browsers the app is tested in.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Browser {
    /// Debian's chromium through chromedriver.
    Chromium,
    /// Debian's firefox-esr through geckodriver (`RIDELAB_GECKODRIVER`, else `geckodriver`
    /// on PATH; `cargo xtask test` builds it from crates.io).
    Firefox,
}

async fn start_browser(browser: Browser) -> (Driver, Client) {
    let port = free_port();
    let profile = std::env::temp_dir().join(format!("ridelab-e2e-{}-{port}", std::process::id()));
    let (driver, caps) = match browser {
        Browser::Chromium => {
            let child = Command::new("chromedriver")
                .arg(format!("--port={port}"))
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("chromedriver not found: apt-get install chromium chromium-driver (cargo xtask test does it)");
            let caps = json!({
                "goog:chromeOptions": {
                    "binary": "/usr/bin/chromium",
                    "args": [
                        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        "--window-size=1400,1100", format!("--user-data-dir={}", profile.display()),
                    ]
                }
            });
            (Driver(child), caps)
        }
        Browser::Firefox => {
            let bin = std::env::var("RIDELAB_GECKODRIVER").unwrap_or_else(|_| "geckodriver".into());
            let child = Command::new(&bin)
                .args(["--port", &port.to_string(), "--log", "error"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap_or_else(|e| panic!("{bin}: {e} (cargo xtask test installs geckodriver)"));
            std::fs::create_dir_all(&profile).unwrap();
            let caps = json!({
                "moz:firefoxOptions": {
                    "binary": "/usr/bin/firefox-esr",
                    "args": ["-headless", "-width=1400", "-height=1100", "-profile", profile.display().to_string()],
                    // The machine's network is closed: nothing to update, report or look up.
                    "prefs": {
                        "app.update.enabled": false,
                        "browser.safebrowsing.malware.enabled": false,
                        "browser.safebrowsing.phishing.enabled": false,
                        "datareporting.policy.dataSubmissionEnabled": false,
                        "toolkit.telemetry.enabled": false,
                        "network.captive-portal-service.enabled": false,
                        "network.connectivity-service.enabled": false
                    }
                }
            });
            (Driver(child), caps)
        }
    };
    let caps: serde_json::Map<String, Value> = serde_json::from_value(caps).unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let conn = hyper_util::client::legacy::connect::HttpConnector::new();
        match ClientBuilder::new(conn).capabilities(caps.clone()).connect(&format!("http://127.0.0.1:{port}")).await {
            Ok(c) => {
                c.set_window_size(1400, 1100).await.ok();
                return (driver, c);
            }
            Err(e) if Instant::now() < deadline => {
                let _ = e;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            Err(e) => panic!("could not start a {browser:?} session: {e}"),
        }
    }
}

async fn js(c: &Client, script: &str) -> Value {
    c.execute(script, vec![]).await.unwrap_or_else(|e| panic!("script failed: {e}\n{script}"))
}

/// Wait until the status bar reports a finished run.
async fn wait_ready(c: &Client) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let s = js(c, "return document.getElementById('status').textContent").await;
        let s = s.as_str().unwrap_or_default().to_string();
        if s.contains("re-ran") || s.contains("reused") {
            return;
        }
        if Instant::now() >= deadline {
            panic!("the page never finished a run; status: {s}; page errors: {:?}", errors(c).await);
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn wait_for(c: &Client, script: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while js(c, script).await != Value::Bool(true) {
        assert!(Instant::now() < deadline, "timed out waiting for: {script}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// Wait until the status bar contains `text` (and is not an error).
async fn wait_status(c: &Client, text: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let v =
            js(c, "const s = document.getElementById('status'); return [s.textContent, s.classList.contains('error')]")
                .await;
        let (t, err) = (v[0].as_str().unwrap_or_default().to_string(), v[1].as_bool().unwrap_or(false));
        assert!(!err, "the page reports an error: {t}");
        if t.contains(text) {
            return;
        }
        assert!(Instant::now() < deadline, "status never showed `{text}`: {t}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn card(c: &Client, metric: &str, mode: &str) -> String {
    let v = js(
        c,
        &format!("return document.querySelector('.card[data-metric={metric}] .v[data-mode={mode}]').textContent"),
    )
    .await;
    v.as_str().unwrap().to_string()
}

/// Non-white pixels of a canvas and a checksum of its pixels.
async fn canvas_stats(c: &Client, id: &str) -> (u64, u64) {
    let v = js(
        c,
        &format!(
            "const c = document.getElementById('{id}'); const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
             let ink = 0, sum = 0; for (let i = 0; i < d.length; i += 4) {{ if (d[i] < 240 || d[i+1] < 240 || d[i+2] < 240) ink++; sum = (sum * 31 + d[i] + 7 * d[i+1] + 13 * d[i+2]) % 1000000007; }}
             return [ink, sum];"
        ),
    )
    .await;
    (v[0].as_u64().unwrap(), v[1].as_u64().unwrap())
}

async fn errors(c: &Client) -> Vec<String> {
    let v = js(c, "return window.__errors").await;
    v.as_array().unwrap().iter().map(|e| e.as_str().unwrap_or_default().to_string()).collect()
}

async fn screenshot(c: &Client, name: &str) {
    let png = c.screenshot().await.unwrap();
    std::fs::write(output_dir().join(name), png).unwrap();
}

/// The shipped module (web/pkg, the `web` profile's wasm32 build) computes what the native
/// model computes: case 1's three modes run in the page through the binding, every metric and
/// every 100th sample of the main series against a native report, within 1e-9 relative (the
/// two builds share one libm; only float contraction could differ). A bad scenario's error
/// names the field.
async fn the_shipped_wasm_matches_the_native_model(c: &Client) {
    let s = ridelab_model::presets::case1();
    let script = format!(
        "const done = arguments[arguments.length - 1];
         (async () => {{
           const m = await import('/pkg/ridelab_browser.js');
           await m.default();
           const out = {{report: JSON.parse(m.runReport({scenario}, 'none,arc,prc', true, 100)), error: null}};
           try {{ m.runReport('{{\"sim\": {{\"dt\": -1}}}}', 'none', false, 1); }}
           catch (e) {{ out.error = String(e && e.message || e); }}
           done(out);
         }})().catch(e => done({{failed: String(e)}}));",
        scenario = serde_json::to_string(&serde_json::to_string(&s).unwrap()).unwrap()
    );
    let got = c.execute_async(&script, vec![]).await.unwrap_or_else(|e| panic!("script failed: {e}"));
    assert!(got.get("failed").is_none(), "{got}");
    let want = ridelab_model::sim::report(
        &s,
        &ridelab_model::Mode::ALL,
        ridelab_model::sim::ReportOptions { series: true, decimate: 100, spectra: None },
    )
    .unwrap();
    let want = serde_json::to_value(&want).unwrap();
    let close = |a: f64, b: f64, scale: f64| a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(scale);
    for mode in ridelab_model::Mode::ALL {
        let (w, g) = (&want["results"][mode.name()], &got["report"]["results"][mode.name()]);
        let metrics = w["metrics"].as_object().unwrap();
        assert!(!metrics.is_empty());
        for (k, v) in metrics {
            match (v.as_f64(), g["metrics"][k].as_f64()) {
                (Some(a), Some(b)) => assert!(close(a, b, 1e-12), "{mode:?} {k}: wasm {b} vs native {a}"),
                _ => assert_eq!(v, &g["metrics"][k], "{mode:?} {k}"),
            }
        }
        for name in ["cabin_acc", "pressure_load", "boom_angle", "valve_cmd"] {
            let (a, b) = (w["series"][name].as_array().unwrap(), g["series"][name].as_array().unwrap());
            assert_eq!(a.len(), b.len(), "{mode:?} {name}");
            assert!(a.len() >= 10, "{mode:?} {name}: {} samples", a.len());
            let scale = a.iter().fold(1e-12f64, |m, x| m.max(x.as_f64().unwrap().abs()));
            for (x, y) in a.iter().zip(b) {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                assert!(close(x, y, scale), "{mode:?} {name}: wasm {y} vs native {x}");
            }
        }
    }
    let error = got["error"].as_str().unwrap_or_else(|| panic!("a negative time step was accepted: {got}"));
    assert!(error.contains("sim.dt"), "the error does not name the field: {error}");
}

/// Bit for bit: the shipped module computes `wasm-core/model/tests/golden/bits.txt` (every preset in
/// every mode: metric, final-state and lift-off bits and a hash of the main series), as the
/// native build does, both run by run and through the ensemble lanes (which WASM compiles
/// without SIMD; no series hash there).
async fn the_shipped_wasm_gives_the_committed_bits(c: &Client) {
    let got = c
        .execute_async(
            "const done = arguments[arguments.length - 1];
             (async () => {
               const m = await import('/pkg/ridelab_browser.js');
               await m.default();
               // A Monte Carlo study split in shares (the page's workers') is the whole study.
               const [sc, spec] = [JSON.stringify(JSON.parse(m.presetsJson())[0].scenario), JSON.stringify({samples: 12, seed: 3})];
               const shares = [m.robustSamples(sc, spec, 0, 5, () => {}), m.robustSamples(sc, spec, 5, 12, () => {})];
               const split = m.robustSummary(sc, spec, `[${shares.join(',')}]`) === m.robustStudy(sc, spec, () => {});
               done({runs: m.goldenBits(false), lanes: m.goldenBits(true), simd: m.simdLanes(), split});
             })().catch(e => done({failed: String(e)}));",
            vec![],
        )
        .await
        .unwrap_or_else(|e| panic!("script failed: {e}"));
    assert!(got.get("failed").is_none(), "{got}");
    assert_eq!(got["simd"], json!(true), "the shipped module's lanes run in SIMD (simd128)");
    assert_eq!(got["split"], json!(true), "a Monte Carlo study in shares gives the whole study's report");
    let golden =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../wasm-core/model/tests/golden/bits.txt"))
            .expect("wasm-core/model/tests/golden/bits.txt");
    let (runs, lanes) = (got["runs"].as_str().unwrap(), got["lanes"].as_str().unwrap());
    assert_eq!(runs.lines().count(), golden.lines().count());
    for (w, g) in golden.lines().zip(runs.lines()) {
        assert_eq!(g, w, "wasm run against the committed bits");
    }
    for (w, g) in ridelab_model::golden::without_series(&golden).lines().zip(lanes.lines()) {
        assert_eq!(g, w, "wasm ensemble lanes against the committed bits");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs chromium, chromium-driver and web/pkg: run by `cargo xtask test`"]
async fn the_app_in_chromium() {
    the_app_in(Browser::Chromium).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs firefox-esr, geckodriver and web/pkg: run by `cargo xtask test`"]
async fn the_app_in_firefox() {
    the_app_in(Browser::Firefox).await;
}

/// Every behaviour of issue 5's test list, in one browser; screenshots are named after it.
async fn the_app_in(browser: Browser) {
    let shot = |name: &str| format!("{}-{name}", format!("{browser:?}").to_lowercase());
    let base = start_app().await;
    let (_driver, c) = start_browser(browser).await;
    c.goto(&base).await.unwrap();
    wait_ready(&c).await;

    // Loads with no console errors, and every chart has drawn content.
    assert_eq!(errors(&c).await, Vec::<String>::new());
    for id in ["chart-cabin", "chart-pressure", "chart-boom", "chart-valve", "chart-road"] {
        let (ink, _) = canvas_stats(&c, id).await;
        assert!(ink > 2000, "{id} looks empty ({ink} inked pixels)");
    }
    assert!(!card(&c, "cabin_acc_rms", "arc").await.is_empty());
    // Before its first results the page shows a skeleton (placeholder cards, shimmering chart
    // frames, a preset list saying it loads), never empty frames; with them, none of it.
    let first = js(
        &c,
        "return fetch('/').then((r) => r.text()).then((t) => {
           const d = new DOMParser().parseFromString(t, 'text/html');
           return [d.body.classList.contains('loading'), d.querySelectorAll('#cards .card.skeleton').length, d.getElementById('preset').options.length,
             document.body.classList.contains('loading'), [...document.querySelectorAll('.card.skeleton')].filter((e) => e.offsetParent).length,
             document.getElementById('cards').getAttribute('aria-busy'), document.getElementById('preset').options[0].value];
         });",
    )
    .await;
    assert_eq!(
        first,
        json!([true, 7, 1, false, 0, "false", "case1"]),
        "the skeleton before and after the first results"
    );
    screenshot(&c, &shot("main-view.png")).await;
    the_shipped_wasm_matches_the_native_model(&c).await;
    the_shipped_wasm_gives_the_committed_bits(&c).await;
    // Case 1 keeps every tire on the ground: no lift-off warning.
    assert_eq!(js(&c, "return document.getElementById('liftoff').hidden").await, Value::Bool(true));

    // Dragging K_f: a run of input events, as a drag produces.
    let none_before = card(&c, "cabin_acc_rms", "none").await;
    let prc_before = card(&c, "cabin_acc_rms", "prc").await;
    let arc_before = card(&c, "cabin_acc_rms", "arc").await;
    let (_, pixels_before) = canvas_stats(&c, "chart-cabin").await;
    js(
        &c,
        "const s = document.getElementById('s-arc-filter_gain');
         for (const v of [-7.3, -7.25, -7.2, -7.15, -7.1]) { s.value = v; s.dispatchEvent(new Event('input', {bubbles: true})); }
         return true;",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    wait_ready(&c).await;
    let status = js(&c, "return document.getElementById('status').textContent").await;
    assert!(
        status.as_str().unwrap().contains("re-ran ARC") && !status.as_str().unwrap().contains("no control"),
        "{status}"
    );
    let arc_after = card(&c, "cabin_acc_rms", "arc").await;
    assert_ne!(arc_before, arc_after, "the ARC card must follow K_f");
    assert_eq!(none_before, card(&c, "cabin_acc_rms", "none").await, "no control is untouched");
    assert_eq!(prc_before, card(&c, "cabin_acc_rms", "prc").await, "PRC is untouched");
    let (_, pixels_after) = canvas_stats(&c, "chart-cabin").await;
    assert_ne!(pixels_before, pixels_after, "the chart must be redrawn");
    let shown = js(&c, "return document.getElementById('s-arc-filter_gain-value').value").await;
    assert_eq!(shown.as_str().unwrap(), "7.94e-8", "the slider shows its value");
    // A log slider speaks its value and unit, not its logarithm.
    let spoken = js(&c, "return document.getElementById('s-arc-filter_gain').getAttribute('aria-valuetext')").await;
    assert_eq!(spoken.as_str().unwrap(), "7.94e-8 V·s/Pa", "aria-valuetext");
    assert_eq!(errors(&c).await, Vec::<String>::new());
    // One polite live region for the page's status; a redraw's timings are shown, not spoken.
    let live =
        js(&c, "return [...document.querySelectorAll('#tune-view [aria-live], [role=status]')].map((e) => e.id)").await;
    assert_eq!(live, serde_json::json!(["announce"]));
    assert!(text(&c, "status").await.contains(" ms"));
    assert!(!text(&c, "announce").await.contains(" ms"), "timings are not announced");
    typed_values_are_checked_by_the_core_and_refused_at_the_field(&c).await;
    time_charts_zoom_pan_and_reset_together_with_two_cursors(&c).await;
    a_baseline_is_pinned_compared_on_the_cards_and_settings_undo(&c).await;
    the_signal_chart_shows_any_series_of_the_runs(&c).await;

    // A scenario change re-runs all three modes: more than the page's frame budget, so the
    // Web Worker runs PRC on the other core while the page runs the other two, and every card
    // follows.
    wait_for(&c, "return document.getElementById('status').textContent.includes('re-ran') && true").await;
    js(&c, "const s = document.getElementById('s-road-speed'); s.value = 8.0; s.dispatchEvent(new Event('input', {bubbles: true})); return true;").await;
    wait_for(&c, "return document.getElementById('status').textContent.includes('re-ran no control, ARC, PRC')").await;
    let status = js(&c, "return document.getElementById('status').textContent").await;
    assert!(
        status.as_str().unwrap().contains("(on the page and in the background at once)"),
        "three runs are shared with the worker: {status}"
    );
    assert_ne!(none_before, card(&c, "cabin_acc_rms", "none").await, "no control follows the speed");
    js(&c, "const s = document.getElementById('s-road-speed'); s.value = 7.0; s.dispatchEvent(new Event('input', {bubbles: true})); return true;").await;
    wait_for(&c, &format!("return document.querySelector('.card[data-metric=cabin_acc_rms] .v[data-mode=none]').textContent === {none_before:?}")).await;
    wait_ready(&c).await;
    assert_eq!(arc_after, card(&c, "cabin_acc_rms", "arc").await, "back at 7 km/h, ARC's run is the same");
    assert_eq!(prc_before, card(&c, "cabin_acc_rms", "prc").await, "back at 7 km/h, the worker's PRC run is the same");
    assert_eq!(errors(&c).await, Vec::<String>::new());

    // A shared link reproduces the same metrics in a fresh page (the address bar follows the
    // settings once a drag pauses for 150 ms).
    tokio::time::sleep(Duration::from_millis(400)).await;
    let url = c.current_url().await.unwrap().to_string();
    assert!(url.contains("#s="), "{url}");
    let metrics_here: Vec<String> = {
        let mut v = Vec::new();
        for m in ["cabin_acc_rms", "pressure_load_rms", "iso_vdv"] {
            for mode in ["none", "arc", "prc"] {
                v.push(card(&c, m, mode).await);
            }
        }
        v
    };
    c.goto("about:blank").await.unwrap();
    c.goto(&url).await.unwrap();
    wait_ready(&c).await;
    let mut metrics_there = Vec::new();
    for m in ["cabin_acc_rms", "pressure_load_rms", "iso_vdv"] {
        for mode in ["none", "arc", "prc"] {
            metrics_there.push(card(&c, m, mode).await);
        }
    }
    assert_eq!(metrics_here, metrics_there);
    let slider = js(&c, "return document.getElementById('s-arc-filter_gain').value").await;
    assert_eq!(slider.as_str().unwrap(), "-7.1");

    // Saving a scenario, reloading the page and opening it restores every slider.
    let sliders = "return Array.from(document.querySelectorAll('.slider input')).map(i => i.id + '=' + i.value).join(';') + ';' + document.getElementById('filter-kind').value + ';' + document.getElementById('pd-enabled').checked";
    js(&c, "const s = document.getElementById('s-arc-kp'); s.value = 123; s.dispatchEvent(new Event('input')); return true;").await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    wait_ready(&c).await;
    let saved_sliders = js(&c, sliders).await;
    js(&c, "document.getElementById('save-name').value = 'e2e tuning'; document.getElementById('save-new').click(); return true;").await;
    wait_for(&c, "return document.getElementById('saved-info').textContent.includes('e2e tuning')").await;
    c.goto(&base).await.unwrap();
    wait_ready(&c).await;
    assert_ne!(js(&c, sliders).await, saved_sliders, "a fresh page starts from the preset");
    wait_for(&c, "return document.getElementById('saved').options.length > 1").await;
    js(&c, "const s = document.getElementById('saved'); s.value = s.options[1].value; s.dispatchEvent(new Event('change')); return true;").await;
    wait_for(&c, "return document.getElementById('saved-info').textContent.includes('e2e tuning')").await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    wait_status(&c, "").await;
    assert_eq!(js(&c, sliders).await, saved_sliders, "every slider restored");

    // A short share link of the opened scenario, edited: it reopens that scenario's revision
    // (its description, Save revision on it) with the edits laid over it.
    set_slider(&c, "s-arc-filter_gain", -6.95).await;
    let edited = js(&c, sliders).await;
    c.find(Locator::Id("share")).await.unwrap().click().await.unwrap();
    wait_status(&c, "Short share link").await;
    let url = js(&c, "return document.getElementById('share-url').value").await.as_str().unwrap().to_string();
    assert!(url.starts_with(&format!("{base}l/")) || url.contains("/l/"), "{url}");
    let code = url.rsplit('/').next().unwrap().to_string();
    assert_eq!(code.len(), 10, "{url}");
    assert!(url.len() < 60, "a short link: {url}");
    c.goto(&url).await.unwrap();
    wait_ready(&c).await;
    wait_for(&c, "return document.getElementById('saved-info').textContent.includes('e2e tuning')").await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    wait_ready(&c).await;
    assert_eq!(js(&c, sliders).await, edited, "the link's edits over the saved revision");
    assert!(text(&c, "preset-description").await.contains("Saved scenario “e2e tuning”"));
    assert_eq!(
        js(&c, "return document.getElementById('save-rev').disabled").await,
        false,
        "a revision can be saved on it"
    );
    assert_eq!(errors(&c).await, Vec::<String>::new());

    // A small sweep launched from the page finishes and draws its chart.
    c.find(Locator::Id("tab-design")).await.unwrap().click().await.unwrap();
    let (locus_ink, _) = canvas_stats(&c, "locus").await;
    assert!(locus_ink > 2000, "root locus drawn");
    js(&c, "document.getElementById('sw-n1').value = 4; document.getElementById('sw-run').click(); return true;").await;
    wait_for(&c, "return document.getElementById('sw-info').textContent.includes('runs done')").await;
    let (sweep_ink, before) = canvas_stats(&c, "sweep").await;
    assert!(sweep_ink > 2000, "sweep chart drawn");
    // The default range is the slider's, in its unit; ARC's variants past the pressure loop's
    // stability limit are crossed out in red, those under the 6 dB margin ringed.
    assert_eq!(text(&c, "sw-a1-unit").await, "V·s/Pa");
    let info = text(&c, "sw-info").await;
    assert!(info.contains("past the pressure loop's stability limit"), "{info}");
    let red = js(
        &c,
        "const c = document.getElementById('sweep'); const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
         let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] > 200 && d[i + 1] < 60 && d[i + 2] < 60) n++; return n;",
    )
    .await;
    assert!(red.as_u64().unwrap() > 20, "the unstable variants are marked in red ({red} px)");
    js(&c, "document.getElementById('sweep').scrollIntoView({block: 'center'}); return true;").await;
    screenshot(&c, &shot("sweep-unstable.png")).await;
    screenshot(&c, &shot("design-view.png")).await;
    // A click loads the nearest variant, marks it, and says so beside the chart after the run.
    js(&c, "const c = document.getElementById('sweep'); const r = c.getBoundingClientRect();
            c.dispatchEvent(new MouseEvent('click', {clientX: r.left + 0.62 * r.width, clientY: r.top + r.height / 2, bubbles: true})); return true;").await;
    wait_for(&c, "return document.getElementById('sw-picked').textContent.includes('Loaded into the live view: Filter gain K_f')").await;
    wait_ready(&c).await;
    let picked = js(&c, "return document.getElementById('sw-picked').textContent").await;
    assert!(picked.as_str().unwrap().contains("V·s/Pa"), "{picked}");
    let (_, after) = canvas_stats(&c, "sweep").await;
    assert_ne!(before, after, "the picked variant is marked");
    // Hovering a point shows its settings, each mode's value and ARC's margin.
    js(&c, "const c = document.getElementById('sweep'); const r = c.getBoundingClientRect();
            c.dispatchEvent(new MouseEvent('mousemove', {clientX: r.left + 0.62 * r.width, clientY: r.top + r.height / 2, bubbles: true})); return true;").await;
    let tip = text(&c, "tooltip").await;
    assert_eq!(js(&c, "return document.getElementById('tooltip').hidden").await, false);
    assert!(tip.contains("Filter gain K_f =") && tip.contains("ARC: ") && tip.contains("gain margin"), "{tip}");
    js(&c, "document.getElementById('sweep').dispatchEvent(new MouseEvent('mouseleave')); return true;").await;
    assert_eq!(js(&c, "return document.getElementById('tooltip').hidden").await, true);
    assert_eq!(errors(&c).await, Vec::<String>::new());

    // A small tuning from the Auto-tune panel: its front is drawn live and at the end, and a
    // click on a point loads that point's gains into the sliders (and the model re-runs).
    let kf = "return document.getElementById('s-arc-filter_gain').value";
    let kf_before = js(&c, kf).await;
    js(
        &c,
        "document.getElementById('at-evals').value = 25; document.getElementById('at-margin').checked = false;
            document.getElementById('at-run').click(); return true;",
    )
    .await;
    wait_for(&c, "return / on the front/.test(document.getElementById('at-info').textContent) && document.getElementById('at-info').textContent.startsWith('tuning')").await;
    let info = js(&c, "return document.getElementById('at-info').textContent").await;
    assert!(info.as_str().unwrap().contains("evaluations"), "{info}");
    // The default objectives conflict (comfort against the valve's effort): a front of more
    // than one point; the progress ends full; a count short of the one asked is explained.
    let points: usize = info
        .as_str()
        .unwrap()
        .split(" points on the front")
        .next()
        .unwrap()
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap_or(0);
    assert!(points > 1, "the default objectives trade off: {info}");
    assert_eq!(js(&c, "return document.getElementById('at-progress').value").await, 1.0);
    let made: usize =
        info.as_str().unwrap().split("tuning ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(made == 25 || info.as_str().unwrap().contains("of the 25 evaluations asked"), "{info}");
    let (front_ink, _) = canvas_stats(&c, "front").await;
    assert!(front_ink > 2000, "front drawn: {info}");
    // Hovering a front point shows its objectives and gains (scanned for, over the plot).
    let tip = js(
        &c,
        "const c = document.getElementById('front'); const r = c.getBoundingClientRect(); const t = document.getElementById('tooltip');
         for (let i = 0; i < 60; i++) for (let j = 0; j < 30; j++) {
           c.dispatchEvent(new MouseEvent('mousemove', {clientX: r.left + r.width * (0.1 + 0.85 * i / 59), clientY: r.top + r.height * (0.1 + 0.8 * j / 29), bubbles: true}));
           if (!t.hidden) return t.textContent;
         }
         return null;",
    )
    .await;
    let tip = tip.as_str().expect("a front point shows its values on hover").to_string();
    assert!(tip.contains("front point") && tip.contains("Filter gain K_f ="), "{tip}");
    js(&c, "document.getElementById('front').dispatchEvent(new MouseEvent('mouseleave')); return true;").await;
    js(&c, "const c = document.getElementById('front'); const r = c.getBoundingClientRect();
            c.dispatchEvent(new MouseEvent('click', {clientX: r.left + 0.5 * r.width, clientY: r.top + 0.5 * r.height, bubbles: true})); return true;").await;
    wait_for(&c, "return document.getElementById('at-picked').textContent.includes('Loaded front point')").await;
    wait_ready(&c).await;
    let picked = js(&c, "return document.getElementById('at-picked').textContent").await;
    let picked = picked.as_str().unwrap().to_string();
    assert!(picked.contains("Filter gain K_f =") && picked.contains("V·s/Pa"), "{picked}");
    // The K_f slider shows the loaded value: the text's value, to its 4 figures.
    let shown: f64 = picked.split("Filter gain K_f = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let slider: f64 = js(&c, kf).await.as_str().unwrap().parse().unwrap();
    assert!((10f64.powf(slider) - shown).abs() <= 0.02 * shown, "slider 10^{slider} vs loaded {shown:e}");
    assert_ne!(js(&c, kf).await, kf_before, "the sliders moved to the point's gains");
    js(&c, "document.getElementById('front').scrollIntoView({block: 'center'}); return true;").await;
    screenshot(&c, &shot("autotune.png")).await;
    assert_eq!(errors(&c).await, Vec::<String>::new());

    // The severe bump launches the machine: the page warns, naming the airborne times.
    js(&c, "const s = document.getElementById('preset'); s.value = 'severe_bump'; s.dispatchEvent(new Event('change')); return true;").await;
    wait_for(&c, "return !document.getElementById('liftoff').hidden").await;
    let warning = js(&c, "return document.getElementById('liftoff').textContent").await;
    assert!(
        warning.as_str().unwrap().contains("Wheels leave the ground") && warning.as_str().unwrap().contains("front"),
        "{warning}"
    );
    screenshot(&c, &shot("lift-off-warning.png")).await;
    assert_eq!(errors(&c).await, Vec::<String>::new());
    js(&c, "const s = document.getElementById('preset'); s.value = 'case1'; s.dispatchEvent(new Event('change')); return true;").await;
    wait_for(&c, "return document.getElementById('liftoff').hidden").await;
    wait_ready(&c).await;

    // A measured run imported as CSV is overlaid and compared with each mode.
    c.find(Locator::Id("tab-tune")).await.unwrap().click().await.unwrap();
    wait_ready(&c).await;
    let (_, cabin_before) = canvas_stats(&c, "chart-cabin").await;
    js(
        &c,
        "let csv = 't,cabin_acc,p_a\\n';
         for (let i = 0; i < 2000; i++) { const t = i * 0.005; csv += `${t},${Math.sin(2 * Math.PI * 2.2 * t) * Math.exp(-0.3 * t)},${4.2e6 + 2e5 * Math.sin(2 * Math.PI * 2.2 * t)}\\n`; }
         const dt = new DataTransfer(); dt.items.add(new File([csv], 'bump-test.csv', { type: 'text/csv' }));
         const input = document.getElementById('measured-file'); input.files = dt.files;
         input.dispatchEvent(new Event('change')); return true;",
    )
    .await;
    wait_for(&c, "return document.querySelectorAll('#measured-info tbody tr').length >= 6").await;
    wait_ready(&c).await;
    let info = js(&c, "return document.getElementById('measured-info').textContent").await;
    assert!(info.as_str().unwrap().contains("bump-test.csv: 2000 samples"), "{info}");
    let (_, cabin_after) = canvas_stats(&c, "chart-cabin").await;
    assert_ne!(cabin_before, cabin_after, "the measured run is drawn over the cab chart");
    screenshot(&c, &shot("measured-overlay.png")).await;
    js(&c, "document.getElementById('measured-clear').click(); return true;").await;
    wait_for(&c, "return document.querySelectorAll('#measured-info tbody tr').length === 0").await;
    assert_eq!(errors(&c).await, Vec::<String>::new());

    // The demo view animates the machine.
    c.find(Locator::Id("tab-demo")).await.unwrap().click().await.unwrap();
    js(
        &c,
        "const s = document.getElementById('scrub'); s.value = 1.5; s.dispatchEvent(new Event('input')); return true;",
    )
    .await;
    let (ink, _) = canvas_stats(&c, "demo").await;
    assert!(ink > 5000, "the side view looks empty");
    screenshot(&c, &shot("demo-view.png")).await;
    assert_eq!(errors(&c).await, Vec::<String>::new());
    c.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs chromium, chromium-driver and web/pkg: run by `cargo xtask test`"]
async fn the_presentation_and_the_charts_in_chromium() {
    the_presentation_and_the_charts_in(Browser::Chromium).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs firefox-esr, geckodriver and web/pkg: run by `cargo xtask test`"]
async fn the_presentation_and_the_charts_in_firefox() {
    the_presentation_and_the_charts_in(Browser::Firefox).await;
}

/// Elements of the presentation (or a selector's) outside the viewport, or whose text
/// overflows its box: each as "tag#id.class: why".
async fn clipped(c: &Client, root: &str) -> Vec<String> {
    let v = js(
        c,
        &format!(
            "const out = []; const W = innerWidth, H = innerHeight;
             for (const el of document.querySelectorAll('{root}, {root} *')) {{
               const r = el.getBoundingClientRect();
               if (r.width === 0 && r.height === 0) continue;
               const name = el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') + (el.className && typeof el.className === 'string' ? '.' + el.className.replaceAll(' ', '.') : '');
               if (r.left < -0.5 || r.top < -0.5 || r.right > W + 0.5 || r.bottom > H + 0.5)
                 out.push(`${{name}}: outside the ${{W}}x${{H}} viewport at [${{r.left.toFixed(0)}}, ${{r.top.toFixed(0)}}, ${{r.right.toFixed(0)}}, ${{r.bottom.toFixed(0)}}]`);
               if (el.scrollWidth > el.clientWidth + 1 && getComputedStyle(el).overflowX !== 'visible')
                 out.push(`${{name}}: text overflows (${{el.scrollWidth}} > ${{el.clientWidth}})`);
             }}
             return out;"
        ),
    )
    .await;
    v.as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect()
}

async fn is_present(c: &Client) -> bool {
    js(c, "return document.body.classList.contains('present') && !document.getElementById('present-view').hidden").await
        == Value::Bool(true)
}

/// Issue 13's checks: the presentation fills 1920x1080 and 1280x720 with nothing clipped, Esc
/// leaves it and Present re-enters it; the overlaid (ghost) view; the charts' cursor readout
/// and one cursor for all views; the instability flag; sweep units and an empty range refused;
/// the share link keeping the view and the shown modes.
async fn the_presentation_and_the_charts_in(browser: Browser) {
    let shot = |name: &str| format!("{}-{name}", format!("{browser:?}").to_lowercase());
    let base = start_app().await;
    let (_driver, c) = start_browser(browser).await;
    c.goto(&base).await.unwrap();
    wait_ready(&c).await;

    // The cursor readout under each chart names every shown mode with its value and unit.
    let move_to = |id: &str, f: f64| {
        format!(
            "const c = document.getElementById('{id}'); const r = c.getBoundingClientRect();
             c.dispatchEvent(new MouseEvent('mousemove', {{clientX: r.left + {f} * r.width, clientY: r.top + r.height / 2, bubbles: true}}));
             return true;"
        )
    };
    js(&c, &move_to("chart-cabin", 0.5)).await;
    let readout = js(&c, "return document.getElementById('readout-cabin').textContent").await;
    let readout = readout.as_str().unwrap().to_string();
    for want in ["t = ", "no control:", "ARC:", "PRC:", "m/s^2"] {
        assert!(readout.contains(want), "cab readout lacks `{want}`: {readout}");
    }
    let pressure = js(&c, "return document.getElementById('readout-pressure').textContent").await;
    assert!(pressure.as_str().unwrap().contains("bar"), "{pressure}");

    // A slider step's redraw measures no text: plotters measures text in the browser by laying
    // out a hidden span in the body, a layout of the whole page each time (it was one a chart).
    js(
        &c,
        "window.__spans = 0; window.__runs = window.__latency.length;
         new MutationObserver((ms) => { for (const m of ms) for (const n of m.addedNodes) if (n.nodeName === 'SPAN') window.__spans++; })
           .observe(document.body, {childList: true});
         const s = document.getElementById('s-arc-filter_gain');
         s.value = Number(s.value) + 0.05; s.dispatchEvent(new Event('input', {bubbles: true}));
         return true;",
    )
    .await;
    wait_for(&c, "return window.__latency.length > window.__runs").await;
    assert_eq!(js(&c, "return window.__spans").await, json!(0), "a redraw measured text in the page");
    // The canvases follow their boxes (kept by a ResizeObserver, not read at each redraw).
    c.set_window_size(1100, 900).await.unwrap();
    wait_for(
        &c,
        "const c = document.getElementById('chart-cabin');
         return c.clientWidth > 0 && c.width === Math.round(c.clientWidth * (window.devicePixelRatio || 1));",
    )
    .await;
    // Nor in the Design view, whose locus and spectrum redraw with every run (their legends are
    // drawn by hand too).
    c.find(Locator::Id("tab-design")).await.unwrap().click().await.unwrap();
    js(
        &c,
        "window.__spans = 0; window.__runs = window.__latency.length;
         const s = document.getElementById('s-arc-filter_gain');
         s.value = Number(s.value) - 0.05; s.dispatchEvent(new Event('input', {bubbles: true}));
         return true;",
    )
    .await;
    wait_for(&c, "return window.__latency.length > window.__runs").await;
    assert_eq!(js(&c, "return window.__spans").await, json!(0), "a Design view redraw measured text in the page");
    c.find(Locator::Id("tab-tune")).await.unwrap().click().await.unwrap();
    // One cursor: scrubbing in Demo moves the Tune charts' cursor.
    c.find(Locator::Id("tab-demo")).await.unwrap().click().await.unwrap();
    js(
        &c,
        "const s = document.getElementById('scrub'); s.value = 2.0; s.dispatchEvent(new Event('input')); return true;",
    )
    .await;
    c.find(Locator::Id("tab-tune")).await.unwrap().click().await.unwrap();
    let readout = js(&c, "return document.getElementById('readout-cabin').textContent").await;
    assert!(readout.as_str().unwrap().contains("t = 2.000 s"), "{readout}");

    // The overlaid view draws one machine across the canvas, not a huge one pushed right.
    c.find(Locator::Id("tab-demo")).await.unwrap().click().await.unwrap();
    js(&c, "const g = document.getElementById('ghost'); g.checked = true; g.dispatchEvent(new Event('change')); return true;").await;
    let halves = js(
        &c,
        "const c = document.getElementById('demo'); const ctx = c.getContext('2d');
         const ink = (x0, x1) => { const d = ctx.getImageData(x0, 0, x1 - x0, c.height).data; let n = 0;
           for (let i = 0; i < d.length; i += 4) if (d[i] < 120 && d[i+1] < 120 && d[i+2] < 160) n++; return n; };
         return [ink(0, c.width / 3 | 0), ink(c.width / 3 | 0, 2 * c.width / 3 | 0), ink(2 * c.width / 3 | 0, c.width)];",
    )
    .await;
    let h: Vec<u64> = halves.as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert!(h.iter().all(|&n| n > 500), "the overlaid machine should span the canvas: ink by thirds {h:?}");
    screenshot(&c, &shot("demo-overlaid.png")).await;
    js(&c, "const g = document.getElementById('ghost'); g.checked = false; g.dispatchEvent(new Event('change')); return true;").await;

    // The presentation at both sizes: nothing outside the viewport or overflowing; Esc leaves
    // it with the sidebar back; Present enters it again (not inverted). Headless browsers'
    // full screen is their own 800x600 screen: here the page's request is granted without
    // changing the window, so the layout is checked at the window's size, the viewport a
    // screen of that size gives; leaving full screen is then signalled as the browser does.
    js(&c, "document.documentElement.requestFullscreen = () => Promise.resolve(); return true;").await;
    for (w, h) in [(1920u32, 1080u32), (1280, 720)] {
        c.set_window_size(w, h).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        c.find(Locator::Id("present")).await.unwrap().click().await.unwrap();
        wait_for(&c, "return document.body.classList.contains('present')").await;
        tokio::time::sleep(Duration::from_millis(500)).await;
        assert!(is_present(&c).await);
        // The scenes in turn: the problem, then ARC and PRC against it with the thesis's figures.
        let head = js(&c, "return document.getElementById('p-headline').textContent").await;
        assert!(head.as_str().unwrap().contains("no control") && head.as_str().unwrap().contains("m/s²"), "{head}");
        for _ in 0..2 {
            c.find(Locator::Id("p-next")).await.unwrap().click().await.unwrap();
        }
        let head = js(&c, "return document.getElementById('p-headline').textContent").await;
        let head = head.as_str().unwrap().to_string();
        assert!(
            head.contains("ARC") && head.contains("PRC") && head.contains("cab vibration") && head.contains('%'),
            "{head}"
        );
        c.find(Locator::Id("p-prev")).await.unwrap().click().await.unwrap();
        let thesis = js(&c, "return document.getElementById('p-notes').textContent").await;
        assert!(
            thesis.as_str().unwrap().contains("thesis") && thesis.as_str().unwrap().contains("−27.0 %"),
            "{thesis}"
        );
        let bad = clipped(&c, "#present-view").await;
        assert!(bad.is_empty(), "{w}x{h}: {bad:#?}");
        let (ink, _) = canvas_stats(&c, "p-stage").await;
        assert!(ink > 5000, "the stage looks empty at {w}x{h}");
        let (ink, _) = canvas_stats(&c, "p-strip").await;
        assert!(ink > 2000, "the strip chart looks empty at {w}x{h}");
        screenshot(&c, &shot(&format!("present-{w}x{h}.png"))).await;
        c.find(Locator::Css("body")).await.unwrap().send_keys(&fantoccini::key::Key::Escape.to_string()).await.unwrap();
        wait_for(&c, "return !document.body.classList.contains('present')").await;
        assert_eq!(
            js(&c, "return getComputedStyle(document.getElementById('controls')).display !== 'none'").await,
            Value::Bool(true),
            "the sidebar is back after Esc"
        );
        c.find(Locator::Id("present")).await.unwrap().click().await.unwrap();
        wait_for(&c, "return document.body.classList.contains('present')").await;
        assert!(is_present(&c).await, "Present after Esc presents again");
        if w == 1920 {
            // The browser leaving full screen (its own Esc) ends the presentation too.
            js(&c, "document.dispatchEvent(new Event('fullscreenchange')); return true;").await;
        } else {
            c.find(Locator::Id("p-exit")).await.unwrap().click().await.unwrap();
        }
        wait_for(&c, "return !document.body.classList.contains('present')").await;
        // Every view at this size, for the record (in Chromium: the screenshots are the
        // deliverable, the layout checks above run in both browsers).
        for v in ["tune", "demo", "design"].into_iter().filter(|_| browser == Browser::Chromium) {
            c.find(Locator::Id(&format!("tab-{v}"))).await.unwrap().click().await.unwrap();
            tokio::time::sleep(Duration::from_millis(300)).await;
            screenshot(&c, &shot(&format!("{v}-{w}x{h}.png"))).await;
        }
    }
    c.set_window_size(1400, 1100).await.unwrap();
    c.find(Locator::Id("tab-tune")).await.unwrap().click().await.unwrap();

    // K_f far past the stability limit: the cards and the slider say so.
    js(&c, "const s = document.getElementById('s-arc-filter_gain'); s.value = s.max; s.dispatchEvent(new Event('input', {bubbles: true})); return true;").await;
    wait_for(&c, "return !document.getElementById('instability').hidden").await;
    let banner = js(&c, "return document.getElementById('instability').textContent").await;
    assert!(banner.as_str().unwrap().contains("unstable"), "{banner}");
    wait_for(&c, "return !document.getElementById('s-arc-filter_gain-flag').hidden").await;
    assert_eq!(js(&c, "return document.querySelectorAll('.card .warn').length > 0").await, Value::Bool(true));
    screenshot(&c, &shot("instability-flag.png")).await;
    js(
        &c,
        "document.querySelector('#s-arc-filter_gain').closest('.slider').querySelector('.reset').click(); return true;",
    )
    .await;
    wait_for(&c, "return document.getElementById('instability').hidden").await;

    // On the flat road no control barely moves: no percentage is made of its noise.
    js(&c, "const s = document.getElementById('preset'); s.value = 'flat'; s.dispatchEvent(new Event('change')); return true;").await;
    // (The flat road's no-control RMS is numerical noise, far below a thousandth of a m/s².)
    wait_for(&c, "return Math.abs(Number(document.querySelector('.card[data-metric=cabin_acc_rms] .v[data-mode=none]').textContent)) < 1e-3").await;
    let r = js(&c, "return document.querySelector('.card[data-metric=cabin_acc_rms] .v[data-mode=arc]').nextElementSibling.textContent").await;
    assert_eq!(r.as_str().unwrap(), "–", "a change over a near-zero baseline");
    // Names and numbers on the cards stay on one line each.
    let wrapped = js(&c, "return Array.from(document.querySelectorAll('.card .m, .card .v, .card .r')).filter(e => e.getClientRects().length > 1 || e.scrollWidth > e.clientWidth + 1).length").await;
    assert_eq!(wrapped, json!(0));
    js(&c, "const s = document.getElementById('preset'); s.value = 'case1'; s.dispatchEvent(new Event('change')); return true;").await;
    wait_for(&c, "return document.getElementById('preset-description').textContent.includes('case 1')").await;
    wait_ready(&c).await;

    // The frequency domain on the random road: spectra drawn on log axes, the daily exposure
    // with its ISO 2631-1 zone, for the stated ride time.
    js(&c, "const s = document.getElementById('preset'); s.value = 'driveway'; s.dispatchEvent(new Event('change')); return true;").await;
    wait_for(&c, "return document.getElementById('preset-description').textContent.includes('ISO 8608')").await;
    c.find(Locator::Id("tab-design")).await.unwrap().click().await.unwrap();
    wait_for(&c, "return document.getElementById('sp-info').textContent.includes('A(8)')").await;
    js(&c, "const h = document.getElementById('sp-hours'); h.value = 4; h.dispatchEvent(new Event('change')); return true;").await;
    let info = js(&c, "return document.getElementById('sp-info').textContent").await;
    let info = info.as_str().unwrap().to_string();
    assert!(info.contains("For 4 h") && info.contains("caution zone") && info.contains("ARC: A(8)"), "{info}");
    let (ink, _) = canvas_stats(&c, "spectrum").await;
    assert!(ink > 2000, "the spectrum chart looks empty");
    for what in ["psd_wk", "transmissibility"] {
        js(&c, &format!("const s = document.getElementById('sp-what'); s.value = '{what}'; s.dispatchEvent(new Event('change')); return true;")).await;
        assert!(canvas_stats(&c, "spectrum").await.0 > 2000, "{what} looks empty");
    }
    js(&c, "document.getElementById('spectrum').scrollIntoView({block: 'center'}); return true;").await;
    screenshot(&c, &shot("spectrum.png")).await;
    // A small Monte Carlo study in the worker: progress, then box plots and the shares.
    js(&c, "document.getElementById('mc-samples').value = 8; document.getElementById('mc-run').click(); return true;")
        .await;
    wait_for(&c, "return document.getElementById('mc-info').textContent.includes('8 samples (seed 1)')").await;
    let mc = js(&c, "return document.getElementById('mc-info').textContent").await;
    assert!(mc.as_str().unwrap().contains("ARC has less cab vibration than no control in"), "{mc}");
    assert!(canvas_stats(&c, "robust").await.0 > 2000, "the box plots look empty");
    assert_eq!(js(&c, "return document.getElementById('mc-progress').value").await, json!(1));
    js(&c, "document.getElementById('robust').scrollIntoView({block: 'center'}); return true;").await;
    screenshot(&c, &shot("robustness.png")).await;
    js(&c, "const s = document.getElementById('preset'); s.value = 'case1'; s.dispatchEvent(new Event('change')); return true;").await;
    wait_for(&c, "return document.getElementById('preset-description').textContent.includes('case 1')").await;

    // Sweeps speak the sliders' units, and an empty range is refused with a message.
    c.find(Locator::Id("tab-design")).await.unwrap().click().await.unwrap();
    let labels =
        js(&c, "return Array.from(document.getElementById('sw-p1').options).map(o => o.textContent).join(' | ')").await;
    let labels = labels.as_str().unwrap().to_string();
    assert!(labels.contains("(km/h)") && labels.contains("(Hz)") && !labels.contains("road.speed"), "{labels}");
    js(
        &c,
        "const p = document.getElementById('sw-p1'); p.value = 'payload.mass'; p.dispatchEvent(new Event('change'));
            document.getElementById('sw-a1').value = 0; document.getElementById('sw-b1').value = 0;
            document.getElementById('sw-run').click(); return true;",
    )
    .await;
    let info = js(&c, "return document.getElementById('sw-info').textContent").await;
    assert!(info.as_str().unwrap().contains("must differ"), "{info}");
    // A two-axis sweep is a heatmap with its colour scale (the strip on the right).
    js(&c, "const set = (id, v) => { const e = document.getElementById(id); e.value = v; e.dispatchEvent(new Event('change')); };
            set('sw-p1', 'road.speed'); set('sw-p2', 'arc.filter_gain');
            document.getElementById('sw-a1').value = 5; document.getElementById('sw-b1').value = 9; document.getElementById('sw-n1').value = 3;
            document.getElementById('sw-n2').value = 3; document.getElementById('sw-run').click(); return true;").await;
    wait_for(&c, "return document.getElementById('sw-info').textContent.includes('runs done')").await;
    let strip = js(
        &c,
        "const c = document.getElementById('sweep'); const w = Math.round(60 * devicePixelRatio);
         const d = c.getContext('2d').getImageData(c.width - w, 0, w, c.height).data; let n = 0;
         for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - d[i+2]) > 60) n++; return n;",
    )
    .await;
    assert!(strip.as_u64().unwrap() > 500, "the heatmap's colour scale is missing ({strip} coloured pixels)");
    screenshot(&c, &shot("sweep-heatmap.png")).await;

    // The share link keeps the view and the shown modes.
    js(&c, "const b = document.getElementById('show-prc'); b.checked = false; b.dispatchEvent(new Event('change')); return true;").await;
    c.find(Locator::Id("tab-demo")).await.unwrap().click().await.unwrap();
    tokio::time::sleep(Duration::from_millis(400)).await;
    let url = c.current_url().await.unwrap().to_string();
    c.goto("about:blank").await.unwrap();
    c.goto(&url).await.unwrap();
    wait_ready(&c).await;
    assert_eq!(js(&c, "return document.getElementById('demo-view').hidden").await, Value::Bool(false), "{url}");
    assert_eq!(js(&c, "return document.getElementById('show-prc').checked").await, Value::Bool(false));
    assert_eq!(js(&c, "return document.querySelectorAll('.v[data-mode=prc]').length").await, json!(0));
    assert_eq!(errors(&c).await, Vec::<String>::new());
    c.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs chromium, chromium-driver and web/pkg: run by `cargo xtask test`"]
async fn the_story_in_chromium() {
    the_story_in(Browser::Chromium).await;
}

/// Open the presentation at scene `scene` (1-based) at `w`x`h`, paused at t = 0.
async fn present_at(c: &Client, base: &str, w: u32, h: u32, scene: usize) {
    viewport(c, w, h).await;
    c.goto(&format!("{base}/?present={scene}")).await.unwrap();
    wait_for(c, "return document.body.classList.contains('present') && document.getElementById('p-headline').children.length > 0").await;
    send(c, "p").await;
    wait_for(c, "return document.getElementById('p-play').textContent.includes('Play')").await;
    js(
        c,
        "const s = document.getElementById('p-scrub'); s.value = 0; s.dispatchEvent(new Event('input')); return true;",
    )
    .await;
}

/// Size the window so that the page's viewport is `w`x`h` (a screen of that size in full
/// screen): the window's own frame is measured and added.
async fn viewport(c: &Client, w: u32, h: u32) {
    let (mut ow, mut oh) = (w, h);
    for _ in 0..10 {
        c.set_window_size(ow, oh).await.unwrap();
        tokio::time::sleep(Duration::from_millis(150)).await;
        let v = js(c, "return [innerWidth, innerHeight]").await;
        let (iw, ih) = (v[0].as_i64().unwrap(), v[1].as_i64().unwrap());
        if (iw, ih) == (w as i64, h as i64) {
            return;
        }
        ow = (ow as i64 + w as i64 - iw).max(100) as u32;
        oh = (oh as i64 + h as i64 - ih).max(100) as u32;
    }
    panic!("the viewport could not be made {w}x{h}");
}

/// Type into the value beside slider `id` (its whole text replaced) and press `key`.
async fn type_value(c: &Client, id: &str, text: &str, key: &str) {
    let field = c.find(Locator::Id(&format!("{id}-value"))).await.unwrap();
    field.clear().await.unwrap();
    field.send_keys(&format!("{text}{key}")).await.unwrap();
}

async fn typed_values_are_checked_by_the_core_and_refused_at_the_field(c: &Client) {
    const ENTER: &str = "\u{E007}";
    const ESCAPE: &str = "\u{E00C}";
    let value = |id: &'static str| async move {
        js(c, &format!("return document.getElementById('{id}-value').value")).await.as_str().unwrap().to_string()
    };
    let attr = |id: &'static str, a: &'static str| async move {
        js(c, &format!("return document.getElementById('{id}').getAttribute('{a}')")).await
    };
    // A typed value is the scenario's, and is run.
    let arc_before = card(c, "cabin_acc_rms", "arc").await;
    type_value(c, "s-arc-filter_gain", "1.2e-7", ENTER).await;
    wait_ready(c).await;
    assert_eq!(value("s-arc-filter_gain").await, "1.20e-7");
    assert_eq!(attr("s-arc-filter_gain", "aria-valuetext").await, "1.20e-7 V·s/Pa");
    assert_ne!(card(c, "cabin_acc_rms", "arc").await, arc_before, "the typed gain was run");
    // Typed to more digits than shown, then left (Tab): the value typed stays, not the shown.
    type_value(c, "s-arc-filter_gain", "1.23456e-7", &format!("{ENTER}\u{E004}")).await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    wait_ready(c).await;
    let kept = js(
        c,
        "const b = location.hash.match(/s=([A-Za-z0-9_-]+)/)[1].replaceAll('-', '+').replaceAll('_', '/');
         const bin = atob(b + '==='.slice((b.length + 3) % 4));
         return JSON.parse(new TextDecoder().decode(Uint8Array.from(bin, (ch) => ch.charCodeAt(0)))).scenario.arc.filter_gain;",
    )
    .await;
    assert_eq!(kept, 1.23456e-7, "the typed value, not the shown one");
    assert_eq!(value("s-arc-filter_gain").await, "1.23e-7");
    // Refused by the core's rule, shown at the field, nothing changed.
    let before = card(c, "cabin_acc_rms", "arc").await;
    type_value(c, "s-arc-filter_tau", "−0.002", ENTER).await;
    let error = js(c, "return document.getElementById('s-arc-filter_tau-error')").await;
    assert!(!error.is_null());
    assert_eq!(attr("s-arc-filter_tau-value", "aria-invalid").await, "true");
    let rule = text(c, "s-arc-filter_tau-error").await;
    assert!(rule.contains("must be"), "the rule is shown at the field: {rule}");
    assert_eq!(js(c, "return document.getElementById('s-arc-filter_tau-error').hidden").await, false);
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert_eq!(card(c, "cabin_acc_rms", "arc").await, before, "a refused value is not run");
    // Not a number: refused too. Escape puts the value back and clears the error.
    type_value(c, "s-arc-filter_tau", "fast", ENTER).await;
    assert!(text(c, "s-arc-filter_tau-error").await.contains("not a number"));
    c.find(Locator::Id("s-arc-filter_tau-value")).await.unwrap().send_keys(ESCAPE).await.unwrap();
    assert_eq!(value("s-arc-filter_tau").await, "0.0010");
    assert_eq!(attr("s-arc-filter_tau-value", "aria-invalid").await, Value::Null);
    assert_eq!(js(c, "return document.getElementById('s-arc-filter_tau-error').hidden").await, true);
    // Back to the slider's value for what follows.
    js(
        c,
        "const s = document.getElementById('s-arc-filter_gain'); s.value = -7.1;
         s.dispatchEvent(new Event('input', {bubbles: true})); return true;",
    )
    .await;
    wait_ready(c).await;
    assert_eq!(card(c, "cabin_acc_rms", "arc").await, arc_before);
    // Valid but implausible (5 s typed for a filter of milliseconds): run, and said under the
    // status bar, by the core's plausibility table; gone when the value is plausible again.
    let shown = || async { js(c, "return document.getElementById('warnings-box').hidden").await == Value::Bool(false) };
    assert!(!shown().await, "a plausible scenario shows no warning");
    type_value(c, "s-arc-filter_tau", "5", ENTER).await;
    wait_ready(c).await;
    assert!(shown().await, "the implausible value is said");
    let said = text(c, "warnings").await;
    assert!(said.contains("arc.filter_tau = 5") && said.contains("plausible"), "{said}");
    type_value(c, "s-arc-filter_tau", "0.001", ENTER).await;
    wait_ready(c).await;
    assert!(!shown().await, "gone with the slip");
    assert_eq!(card(c, "cabin_acc_rms", "arc").await, arc_before);
    assert_eq!(errors(c).await, Vec::<String>::new());
}

/// The time span a chart's readout states when no cursor is on it ("a–b s:"), s.
async fn shown_span(c: &Client, kind: &str) -> (f64, f64) {
    let t = js(c, &format!("return document.querySelector('#readout-{kind} .t').textContent")).await;
    let t = t.as_str().unwrap().trim_end_matches(':').trim_end_matches(" s").replace('−', "-");
    let (a, b) = t.split_once('–').unwrap_or_else(|| panic!("no span in {t:?}"));
    (a.parse().unwrap(), b.parse().unwrap())
}

/// Dispatch a mouse event on chart `kind` at fraction `f` of its plot's width (or on the
/// window for moves and releases), with `extra` event fields.
async fn mouse(c: &Client, kind: &str, ty: &str, f: f64, extra: &str) {
    js(
        c,
        &format!(
            "const c = document.getElementById('chart-{kind}'); const r = c.getBoundingClientRect();
             const x = r.left + r.width * (0.1 + 0.85 * {f}), y = r.top + r.height / 2;
             const target = ['mousemove', 'mouseup'].includes('{ty}') && {window} ? window : c;
             const Ev = '{ty}' === 'wheel' ? WheelEvent : MouseEvent;
             target.dispatchEvent(new Ev('{ty}', {{clientX: x, clientY: y, bubbles: true, cancelable: true, button: 0, {extra}}}));
             return true;",
            window = !extra.contains("onCanvas")
        ),
    )
    .await;
}

async fn time_charts_zoom_pan_and_reset_together_with_two_cursors(c: &Client) {
    let full = shown_span(c, "cabin").await;
    assert_eq!(text(c, "zoom-info").await, "whole run");
    // The wheel zooms about the pointer; every time chart shows the same window.
    for _ in 0..4 {
        mouse(c, "cabin", "wheel", 0.5, "deltaY: -100").await;
    }
    wait_ready(c).await;
    let zoomed = shown_span(c, "cabin").await;
    assert!(zoomed.1 - zoomed.0 < 0.5 * (full.1 - full.0), "{zoomed:?} within {full:?}");
    assert!(zoomed.0 > full.0 && zoomed.1 < full.1, "{zoomed:?}");
    for kind in ["pressure", "boom", "valve", "road"] {
        assert_eq!(shown_span(c, kind).await, zoomed, "{kind} shares the window");
    }
    assert!(text(c, "zoom-info").await.starts_with("showing"));
    // A drag to the left pans to later times by the span dragged.
    mouse(c, "cabin", "mousedown", 0.6, "").await;
    mouse(c, "cabin", "mousemove", 0.4, "").await;
    mouse(c, "cabin", "mouseup", 0.4, "").await;
    let panned = shown_span(c, "cabin").await;
    let width = zoomed.1 - zoomed.0;
    assert!((panned.1 - panned.0 - width).abs() < 0.02 * width, "a pan keeps the width: {panned:?}");
    assert!(panned.0 > zoomed.0 + 0.1 * width, "dragged left, later times: {zoomed:?} → {panned:?}");
    // Shift+drag zooms to the span dragged.
    mouse(c, "cabin", "mousedown", 0.2, "shiftKey: true").await;
    mouse(c, "cabin", "mousemove", 0.7, "shiftKey: true").await;
    mouse(c, "cabin", "mouseup", 0.7, "shiftKey: true").await;
    let boxed = shown_span(c, "cabin").await;
    let (w0, w1) = panned;
    let at = |f: f64| w0 + (w1 - w0) * f;
    assert!((boxed.1 - boxed.0) < 0.7 * (w1 - w0) && boxed.0 > at(0.1) && boxed.1 < at(0.9), "{panned:?} → {boxed:?}");
    // A double click shows the whole run again.
    mouse(c, "cabin", "dblclick", 0.5, "onCanvas: 1").await;
    assert_eq!(shown_span(c, "cabin").await, full);
    assert_eq!(text(c, "zoom-info").await, "whole run");
    // Two cursors: their times, Δt, and each line's values and Δ; B drawn dashed on the canvas.
    let (_, before) = canvas_stats(c, "chart-cabin").await;
    c.find(Locator::Id("two-cursors")).await.unwrap().click().await.unwrap();
    wait_ready(c).await;
    let readout = text(c, "readout-cabin").await;
    assert!(readout.contains("Δt =") && readout.contains("A ") && readout.contains("B "), "{readout}");
    assert_eq!(readout.matches(", Δ ").count(), 3, "a Δ per mode: {readout}");
    let (_, after) = canvas_stats(c, "chart-cabin").await;
    assert_ne!(before, after, "the cursors are drawn");
    screenshot(c, "tune-two-cursors.png").await;
    // A click moves the nearer cursor (B sits two thirds along): B to 0.9 of the plot.
    mouse(c, "cabin", "mousedown", 0.9, "").await;
    mouse(c, "cabin", "mouseup", 0.9, "").await;
    let moved = text(c, "readout-cabin").await;
    assert_ne!(moved, readout);
    let dt: f64 = moved.split("Δt = ").nth(1).unwrap().split(' ').next().unwrap().replace('−', "-").parse().unwrap();
    assert!(dt > 0.5 * (full.1 - full.0), "B moved to 0.9 of the run: Δt = {dt}");
    // A focused chart takes the keys: → moves cursor A.
    c.find(Locator::Id("chart-cabin")).await.unwrap().send_keys("\u{E014}").await.unwrap();
    assert_ne!(text(c, "readout-cabin").await, moved, "→ moved cursor A");
    c.find(Locator::Id("two-cursors")).await.unwrap().click().await.unwrap();
    c.find(Locator::Id("zoom-reset")).await.unwrap().click().await.ok();
    js(c, "document.getElementById('chart-cabin').dispatchEvent(new KeyboardEvent('keydown', {key: 'Escape', bubbles: true})); return true;").await;
    assert_eq!(errors(c).await, Vec::<String>::new());
}

/// The change against the baseline on metric `metric`'s card for `mode` ("Δ −3.2 %"), or None.
async fn against_baseline(c: &Client, metric: &str, mode: &str) -> Option<String> {
    js(c, &format!("return document.querySelector('.card[data-metric=\"{metric}\"] .b[data-mode=\"{mode}\"]')?.textContent ?? null"))
        .await
        .as_str()
        .map(str::to_string)
}

async fn set_slider(c: &Client, id: &str, v: f64) {
    js(
        c,
        &format!("const s = document.getElementById('{id}'); s.value = {v}; s.dispatchEvent(new Event('input', {{bubbles: true}})); return true;"),
    )
    .await;
    tokio::time::sleep(Duration::from_millis(100)).await;
    wait_ready(c).await;
}

async fn a_baseline_is_pinned_compared_on_the_cards_and_settings_undo(c: &Client) {
    let click = |id: &'static str| async move { c.find(Locator::Id(id)).await.unwrap().click().await.unwrap() };
    assert_eq!(against_baseline(c, "cabin_acc_rms", "arc").await, None, "no baseline, no column");
    assert_eq!(
        js(c, "return document.getElementById('kept-empty').hidden").await,
        false,
        "an empty state says what to do"
    );
    let (_, plain) = canvas_stats(c, "chart-cabin").await;
    click("keep-baseline").await;
    assert!(text(c, "status").await.contains("Kept the current runs"));
    assert_eq!(js(c, "return document.querySelectorAll('#kept-list .kept-item.baseline').length").await, 1);
    assert_eq!(
        against_baseline(c, "cabin_acc_rms", "arc").await.as_deref(),
        Some("Δ ±0.0 %"),
        "the same runs as the baseline"
    );
    assert!(text(c, "kept-list").await.contains("same settings as now"));
    // A change of K_f: ARC's card moves against the baseline, the others do not; the kept set
    // names the setting that differs; the baseline's lines are drawn under the live ones.
    set_slider(c, "s-arc-filter_gain", -6.9).await;
    let arc = against_baseline(c, "cabin_acc_rms", "arc").await.unwrap();
    assert!(arc.starts_with("Δ −") || arc.starts_with("Δ +"), "ARC moved: {arc}");
    assert_ne!(arc, "Δ ±0.0 %");
    assert_eq!(against_baseline(c, "cabin_acc_rms", "none").await.as_deref(), Some("Δ ±0.0 %"));
    assert_eq!(against_baseline(c, "cabin_acc_rms", "prc").await.as_deref(), Some("Δ ±0.0 %"));
    let list = text(c, "kept-list").await;
    assert!(list.contains("Filter gain K_f 7.94e-8 → 1.26e-7"), "{list}");
    let (_, with_baseline) = canvas_stats(c, "chart-cabin").await;
    screenshot(c, "tune-baseline.png").await;
    // Hidden: no dashed lines, no column; shown again: both back.
    js(c, "document.querySelector('#kept-list input[type=checkbox]').click(); return true;").await;
    let (_, hidden) = canvas_stats(c, "chart-cabin").await;
    assert_ne!(hidden, with_baseline, "the baseline's lines are drawn while shown");
    assert_eq!(against_baseline(c, "cabin_acc_rms", "arc").await, None);
    js(c, "document.querySelector('#kept-list input[type=checkbox]').click(); return true;").await;
    assert!(against_baseline(c, "cabin_acc_rms", "arc").await.is_some());
    assert_ne!(plain, with_baseline);
    // A second kept set, and the export: every metric of the current and kept runs.
    click("keep-run").await;
    click("kept-csv").await;
    let csv = js(c, "return window.__downloads.at(-1).text()").await;
    let csv = csv.as_str().unwrap();
    assert!(csv.starts_with("run,mode,cabin_acc_rms (m/s^2)"), "{csv}");
    assert_eq!(csv.lines().filter(|l| l.starts_with("\"Baseline 1\",")).count(), 3, "{csv}");
    assert_eq!(csv.lines().filter(|l| l.starts_with("\"Run 2\",")).count(), 3, "{csv}");
    click("kept-json").await;
    let doc: Value =
        serde_json::from_str(js(c, "return window.__downloads.at(-1).text()").await.as_str().unwrap()).unwrap();
    let gains: Vec<f64> =
        doc["kept"].as_array().unwrap().iter().map(|k| k["scenario"]["arc"]["filter_gain"].as_f64().unwrap()).collect();
    let now = doc["current"]["scenario"]["arc"]["filter_gain"].as_f64().unwrap();
    assert!(
        (gains[0] - 10f64.powf(-7.1)).abs() < 1e-12 && gains[1] == now,
        "the settings of each: {gains:?}, now {now}"
    );
    assert_eq!(doc["kept"][0]["baseline"], true);
    // Undo: K_f back (its field and the baseline's Δ), redo: forward again.
    tokio::time::sleep(Duration::from_millis(500)).await;
    click("undo").await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    wait_ready(c).await;
    let kf = js(c, "return document.getElementById('s-arc-filter_gain-value').value").await;
    assert_eq!(kf, "7.94e-8");
    assert_eq!(against_baseline(c, "cabin_acc_rms", "arc").await.as_deref(), Some("Δ ±0.0 %"));
    click("redo").await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    wait_ready(c).await;
    assert_eq!(js(c, "return document.getElementById('s-arc-filter_gain-value').value").await, "1.26e-7");
    // Let both go; back to the slider's value.
    for _ in 0..2 {
        js(c, "document.querySelector('#kept-list .drop').click(); return true;").await;
    }
    // Names stay unique: the next set is the third kept, whatever was let go.
    click("keep-run").await;
    assert_eq!(js(c, "return document.querySelector('#kept-list input.name').value").await, "Run 3");
    js(c, "document.querySelector('#kept-list .drop').click(); return true;").await;
    set_slider(c, "s-arc-filter_gain", -7.1).await;
    assert_eq!(js(c, "return document.querySelectorAll('#kept-list .kept-item').length").await, 0);
    assert_eq!(against_baseline(c, "cabin_acc_rms", "arc").await, None);
    assert_eq!(errors(c).await, Vec::<String>::new());
}

async fn the_signal_chart_shows_any_series_of_the_runs(c: &Client) {
    // Every output series but time is offered, each with its unit.
    let options = js(c, "return [...document.getElementById('signal-name').options].map((o) => o.value)").await;
    let options: Vec<String> = serde_json::from_value(options).unwrap();
    for name in [
        "pitch_rate",
        "p_a",
        "p_b",
        "cylinder_position",
        "flow",
        "pitch",
        "heave",
        "accumulator_pressure",
        "filter_cmd",
        "tire_force_front",
        "tire_force_rear",
    ] {
        assert!(options.contains(&name.to_string()), "{name} in {options:?}");
    }
    assert!(!options.contains(&"t".to_string()));
    assert_eq!(options.len(), ridelab_model::series::SERIES.len() - 1);
    let (ink, _) = canvas_stats(c, "chart-signal").await;
    assert!(ink > 2000, "the signal chart draws its default ({ink} inked pixels)");
    let mut seen = Vec::new();
    for (name, unit) in [("p_a", "bar"), ("cylinder_position", "m"), ("accumulator_pressure", "bar")] {
        js(c, &format!("const s = document.getElementById('signal-name'); s.value = '{name}'; s.dispatchEvent(new Event('change')); return true;")).await;
        let readout = text(c, "readout-signal").await;
        assert!(readout.contains(&format!(" {unit}")), "{name}: {readout}");
        let (_, pixels) = canvas_stats(c, "chart-signal").await;
        assert!(!seen.contains(&pixels), "{name} drew a chart of its own");
        seen.push(pixels);
    }
    // The accumulator is PRC's alone: one line, PRC's.
    let readout = text(c, "readout-signal").await;
    assert!(readout.contains("PRC") && !readout.contains("ARC") && !readout.contains("no control"), "{readout}");
    assert_eq!(errors(c).await, Vec::<String>::new());
}

/// A key pressed in the presentation, as a clicker or a keyboard sends it.
async fn send(c: &Client, key: &str) {
    c.find(Locator::Id("present-view")).await.unwrap().send_keys(key).await.unwrap();
}

async fn text(c: &Client, id: &str) -> String {
    js(c, &format!("return document.getElementById('{id}').textContent")).await.as_str().unwrap_or_default().to_string()
}

/// The height (px from the stage's top) of each machine's highest pixel of its own colour at
/// each time in `times`: the cab roof (the machine's highest point; trails are drawn
/// translucent, the meters and labels in no mode's colour). Scrubbed by the presentation's
/// own time slider. `[left machine, right machine]` per time.
async fn roof_tops(c: &Client, modes: [&str; 2], times: &[f64]) -> Vec<[f64; 2]> {
    let v = js(
        c,
        &format!(
            "const modes = {modes:?}; const times = {times:?};
             const hex = (m) => getComputedStyle(document.documentElement).getPropertyValue('--' + m).trim();
             const rgb = (h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16));
             const cols = modes.map((m) => rgb(hex(m)));
             const s = document.getElementById('p-scrub'); const c = document.getElementById('p-stage');
             const ctx = c.getContext('2d'); const out = [];
             for (const t of times) {{
               s.value = t; s.dispatchEvent(new Event('input'));
               const d = ctx.getImageData(0, 0, c.width, c.height).data; const row = [];
               for (let k = 0; k < 2; k++) {{
                 const [r, g, b] = cols[k]; const x0 = Math.round(k * c.width / 2), x1 = Math.round(x0 + 0.4 * c.width);
                 let top = NaN;
                 search: for (let y = 0; y < c.height; y++) for (let x = x0; x < x1; x++) {{
                   const i = 4 * (y * c.width + x);
                   if (Math.abs(d[i] - r) < 10 && Math.abs(d[i+1] - g) < 10 && Math.abs(d[i+2] - b) < 10) {{ top = y; break search; }}
                 }}
                 row.push(top);
               }}
               out.push(row);
             }}
             return out;"
        ),
    )
    .await;
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| [r[0].as_f64().unwrap_or(f64::NAN), r[1].as_f64().unwrap_or(f64::NAN)])
        .collect()
}

/// Issue 27's checks: the story told in scenes from the back of a room. At 1280x720 and
/// 1920x1080 the no-control cab travels at least 5 % of the stage and, once the bump has
/// passed (t ≥ 5 s), at least 1.5 times as far as ARC's, read from the canvas with both at one
/// exaggeration; the presenter's keys; a speed change keeping the clock; 3840x2160 with nothing
/// clipped; the Demo view at 1280x720; a near-limit K_f's figures shown as invalid; and a
/// screenshot of every scene at the three sizes.
async fn the_story_in(browser: Browser) {
    let shot = |name: &str| format!("{}-{name}", format!("{browser:?}").to_lowercase());
    let base = start_app().await;
    let (_driver, c) = start_browser(browser).await;
    c.goto(&base).await.unwrap();
    wait_ready(&c).await;
    js(&c, "document.documentElement.requestFullscreen = () => Promise.resolve(); return true;").await;

    // The difference, visible: both cabs' travel read from the canvas over the loop.
    let times: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
    for (w, h) in [(1280u32, 720u32), (1920, 1080)] {
        present_at(&c, &base, w, h, 2).await;
        let stage = js(&c, "return document.getElementById('p-stage').height").await.as_f64().unwrap();
        let tops = roof_tops(&c, ["none", "arc"], &times).await;
        assert!(
            tops.iter().all(|r| r[0].is_finite() && r[1].is_finite()),
            "{w}x{h}: a machine was not found: {tops:?}"
        );
        let travel = |k: usize, from: f64| {
            let v: Vec<f64> = tops.iter().zip(&times).filter(|(_, t)| **t >= from - 1e-9).map(|(r, _)| r[k]).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        let (none_all, none_late, arc_late) = (travel(0, 0.0), travel(0, 5.0), travel(1, 5.0));
        let ex = text(&c, "p-ex").await;
        println!(
            "{w}x{h}: stage {stage} px, {ex}; no control's cab travels {none_all} px over the loop ({:.1} %), from 5 s {none_late} px against ARC's {arc_late} px ({:.2}x)",
            100.0 * none_all / stage,
            none_late / arc_late
        );
        assert!(none_all >= 0.05 * stage, "{w}x{h}: the no-control cab moves {none_all} px of {stage}");
        assert!(none_late >= 1.5 * arc_late, "{w}x{h}: from 5 s, no control {none_late} px against ARC {arc_late} px");
        assert!(ex.contains("auto") && ex.contains("both machines"), "{ex}");
        js(&c, "const s = document.getElementById('p-scrub'); s.value = 5; s.dispatchEvent(new Event('input')); return true;").await;
        assert_eq!(text(&c, "p-clock").await, "t = 5.00 s");
        let bad = clipped(&c, "#present-view").await;
        assert!(bad.is_empty(), "{w}x{h}: {bad:#?}");
    }

    // The presenter's keys.
    present_at(&c, &base, 1920, 1080, 1).await;
    assert!(text(&c, "p-step").await.starts_with("1 / 4"));
    for (key, want) in [
        (fantoccini::key::Key::PageDown.to_string(), "2 / 4"),
        (" ".to_string(), "3 / 4"),
        (fantoccini::key::Key::Right.to_string(), "4 / 4"),
        (fantoccini::key::Key::PageUp.to_string(), "3 / 4"),
        (fantoccini::key::Key::Left.to_string(), "2 / 4"),
    ] {
        send(&c, &key).await;
        let step = text(&c, "p-step").await;
        assert!(step.starts_with(want), "after {key:?}: {step}");
    }
    let ex0 = text(&c, "p-ex").await;
    send(&c, "+").await;
    let ex1 = text(&c, "p-ex").await;
    assert!(ex1 != ex0 && !ex1.contains("auto"), "{ex0} → {ex1}");
    send(&c, "-").await;
    send(&c, "-").await;
    assert!(text(&c, "p-ex").await != ex1);
    send(&c, "a").await;
    assert_eq!(text(&c, "p-ex").await, ex0, "A returns to the automatic exaggeration");
    send(&c, ".").await;
    send(&c, ".").await;
    assert_eq!(text(&c, "p-clock").await, "t = 1.00 s");
    send(&c, &fantoccini::key::Key::Home.to_string()).await;
    assert_eq!(text(&c, "p-clock").await, "t = 0.00 s");
    send(&c, "p").await;
    wait_for(&c, "return document.getElementById('p-play').textContent.includes('Pause')").await;
    // A speed change keeps the clock: across it the clock moves no more than the frames
    // between the two readings played at the faster speed.
    let v = c
        .execute_async(
            "const done = arguments[arguments.length - 1];
             const frame = () => new Promise((r) => requestAnimationFrame(() => r(performance.now())));
             const clock = () => Number(document.getElementById('p-clock').textContent.replace(/[^0-9.]/g, ''));
             (async () => {
               await new Promise((r) => setTimeout(r, 1200));
               const out = [];
               for (const key of [']', '[', '[']) {
                 const a = await frame(); const t0 = clock();
                 document.getElementById('present-view').dispatchEvent(new KeyboardEvent('keydown', {key, bubbles: true}));
                 const b = await frame(); await frame(); const t1 = clock();
                 out.push({key, dt: t1 - t0, wall: (performance.now() - a) / 1000, speed: document.getElementById('p-speed').textContent});
               }
               done(out);
             })();",
            vec![],
        )
        .await
        .unwrap();
    for x in v.as_array().unwrap() {
        let (dt, wall) = (x["dt"].as_f64().unwrap(), x["wall"].as_f64().unwrap());
        assert!(dt >= -0.011 && dt <= 2.0 * wall + 0.011, "speed change {x}: the clock jumped");
    }
    assert!(text(&c, "p-speed").await.starts_with("0.5×"), "] then [ [ from 1×");
    send(&c, &fantoccini::key::Key::Escape.to_string()).await;
    wait_for(&c, "return !document.body.classList.contains('present')").await;
    // Present starts at t = 0, whatever the clock was.
    js(&c, "document.getElementById('tab-demo').click(); const s = document.getElementById('scrub'); s.value = 6; s.dispatchEvent(new Event('input')); return true;").await;
    c.find(Locator::Id("present")).await.unwrap().click().await.unwrap();
    wait_for(&c, "return document.body.classList.contains('present')").await;
    let t = text(&c, "p-clock").await;
    let t: f64 = t.trim_start_matches("t = ").trim_end_matches(" s").parse().unwrap();
    assert!(t < 1.0, "Present started at t = {t}");
    send(&c, &fantoccini::key::Key::Escape.to_string()).await;

    // Every scene at the three sizes, nothing clipped; at 3840x2160 the type grows with the
    // screen (the headline at least 4 % of the height) and the labels stay on the stage.
    for (w, h) in [(1280u32, 720u32), (1920, 1080), (3840, 2160)] {
        for scene in 1..=4 {
            present_at(&c, &base, w, h, scene).await;
            if scene == 4 {
                wait_for(&c, "return document.getElementById('p-notes').textContent.includes('machines drawn')").await;
                let head = text(&c, "p-headline").await;
                assert!(head.contains("ARC") && head.contains('%'), "{head}");
            }
            js(&c, "const s = document.getElementById('p-scrub'); s.value = 2.5; s.dispatchEvent(new Event('input')); return true;").await;
            let bad = clipped(&c, "#present-view").await;
            assert!(bad.is_empty(), "{w}x{h} scene {scene}: {bad:#?}");
            let sizes = js(
                &c,
                "const px = (sel) => parseFloat(getComputedStyle(document.querySelector(sel)).fontSize);
                 const st = document.getElementById('p-stage').getBoundingClientRect();
                 const tags = Array.from(document.querySelectorAll('.p-tag')).map((t) => t.getBoundingClientRect());
                 return {line: px('.p-line'), h: innerHeight, tagsIn: tags.every((r) => r.top >= st.top && r.bottom <= st.bottom && r.right <= st.right)};",
            )
            .await;
            assert!(sizes["line"].as_f64().unwrap() >= 0.04 * sizes["h"].as_f64().unwrap(), "{w}x{h}: {sizes}");
            assert_eq!(sizes["tagsIn"], Value::Bool(true), "{w}x{h} scene {scene}: a label leaves the stage");
            let (ink, _) = canvas_stats(&c, "p-stage").await;
            assert!(ink > 5000, "the stage looks empty at {w}x{h}, scene {scene}");
            screenshot(&c, &shot(&format!("present-scene{scene}-{w}x{h}.png"))).await;
        }
    }
    // The ARC scene names the thesis's figure and why ours differs, from a live study.
    present_at(&c, &base, 1920, 1080, 2).await;
    wait_for(&c, "return document.getElementById('p-notes').textContent.includes('of the critical gain ours gives')")
        .await;
    let notes = text(&c, "p-notes").await;
    assert!(notes.contains("thesis") && notes.contains("−50.0 %") && notes.contains("6 dB"), "{notes}");
    send(&c, &fantoccini::key::Key::Escape.to_string()).await;

    // The Demo view fits 1280x720: the machine and its road above the fold, the player on one
    // line; overlaid, no control's outline is drawn over ARC.
    viewport(&c, 1280, 720).await;
    c.goto(&format!("{base}/?view=demo")).await.unwrap();
    wait_ready(&c).await;
    let fit = js(
        &c,
        "const r = document.getElementById('demo').getBoundingClientRect();
         const p = document.querySelector('#demo-view .player');
         const tallest = Math.max(...Array.from(p.children).map((e) => e.getBoundingClientRect().height));
         return {bottom: r.bottom, h: innerHeight, lines: p.getBoundingClientRect().height < 1.6 * tallest ? 1 : 2, height: r.height};",
    )
    .await;
    screenshot(&c, &shot("demo-1280x720.png")).await;
    assert!(
        fit["bottom"].as_f64().unwrap() <= fit["h"].as_f64().unwrap(),
        "the demo canvas ends below the fold: {fit}"
    );
    assert!(fit["height"].as_f64().unwrap() >= 300.0, "{fit}");
    assert_eq!(fit["lines"], json!(1), "the player wraps: {fit}");
    js(&c, "const g = document.getElementById('ghost'); g.checked = true; g.dispatchEvent(new Event('change')); return true;").await;
    let outline = js(
        &c,
        "const hex = getComputedStyle(document.documentElement).getPropertyValue('--none').trim();
         const [r, g, b] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
         const c = document.getElementById('demo'); const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
         let n = 0; for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - r) < 10 && Math.abs(d[i+1] - g) < 10 && Math.abs(d[i+2] - b) < 10) n++;
         return n;",
    )
    .await;
    assert!(outline.as_u64().unwrap() > 300, "no control's outline is not visible over ARC ({outline} px)");
    screenshot(&c, &shot("demo-overlaid-1280x720.png")).await;

    // Near the limit: K_f at 0.8 of the loop's critical gain settles, yet its margin is under
    // 6 dB: ARC's figures are struck through, never green, and the reserved banner says why
    // without moving the cards.
    c.set_window_size(1400, 1100).await.unwrap();
    c.goto(&base).await.unwrap();
    wait_ready(&c).await;
    let cards_top = js(&c, "return document.getElementById('cards').getBoundingClientRect().top").await;
    js(&c, "const s = document.getElementById('s-arc-filter_gain'); s.value = Math.log10(2.6e-7); s.dispatchEvent(new Event('input', {bubbles: true})); return true;").await;
    wait_for(&c, "return !document.getElementById('instability').hidden").await;
    let banner = text(&c, "instability").await;
    assert!(banner.contains("near the stability limit") && banner.contains("dB"), "{banner}");
    assert_eq!(
        js(&c, "return document.getElementById('cards').getBoundingClientRect().top").await,
        cards_top,
        "the banner moved the cards"
    );
    let cab = js(&c, "const r = document.querySelector('.card[data-metric=cabin_acc_rms] .v[data-mode=arc]').nextElementSibling; return [r.className, r.textContent]").await;
    assert!(cab[0].as_str().unwrap().contains("invalid") && !cab[0].as_str().unwrap().contains("better"), "{cab}");
    let green = js(&c, "return Array.from(document.querySelectorAll('.v[data-mode=arc]')).filter((v) => v.nextElementSibling.classList.contains('better')).length").await;
    assert_eq!(green, json!(0), "a near-limit ARC figure is shown as an improvement");
    assert!(!text(&c, "s-arc-filter_gain-flag").await.is_empty());
    screenshot(&c, &shot("near-limit.png")).await;
    c.find(Locator::Id("present")).await.unwrap().click().await.unwrap();
    wait_for(&c, "return document.body.classList.contains('present')").await;
    send(&c, &fantoccini::key::Key::PageDown.to_string()).await;
    wait_for(&c, "return document.querySelectorAll('#p-headline .num.invalid').length === 2").await;
    assert_eq!(js(&c, "return document.querySelectorAll('#p-headline .arc .num.better').length").await, json!(0));
    assert!(text(&c, "p-headline").await.contains("not a result"));
    screenshot(&c, &shot("present-near-limit.png")).await;
    assert_eq!(errors(&c).await, Vec::<String>::new());
    c.close().await.unwrap();
}

/// The browser loop benchmark (docs/performance.md):
/// `cargo test --release -p ridelab-tests --test e2e browser_loop -- --ignored --nocapture`.
/// 100 scripted K_f slider moves, one per frame: from the `input` event to the last chart
/// redrawn (median, 95th percentile), and the WASM ARC run alone. `RIDELAB_BENCH_SLIDER=s-payload-mass`
/// (any slider's id) moves that slider instead, over 20 % to 35 % of its range: a scenario
/// slider re-runs all three modes. `RIDELAB_BENCH_WEB=<dir>` serves another build of the app
/// (a baseline) from the same test binary.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "benchmark: run explicitly"]
async fn browser_loop_benchmark() {
    // RIDELAB_BROWSER=firefox for Firefox; RIDELAB_BENCH_INLINE=1 for runs on the page's
    // thread instead of the Web Worker (the page's `?inline` switch), for comparison.
    let browser = match std::env::var("RIDELAB_BROWSER").as_deref() {
        Ok("firefox") => Browser::Firefox,
        _ => Browser::Chromium,
    };
    let inline = std::env::var("RIDELAB_BENCH_INLINE").is_ok_and(|v| v == "1");
    let slider = std::env::var("RIDELAB_BENCH_SLIDER").unwrap_or_else(|_| "s-arc-filter_gain".to_string());
    let base = start_app().await;
    let (_driver, c) = start_browser(browser).await;
    c.goto(&format!("{base}/{}", if inline { "?inline" } else { "" })).await.unwrap();
    wait_ready(&c).await;
    let v = c
        .execute_async(
            "const done = arguments[arguments.length - 1];
             (async () => {
               const s = document.getElementById(arguments[0]);
               // K_f's slider is logarithmic (the figures in docs/performance.md move it over
               // -7.6 to -7.0); any other over 20 % to 35 % of its range.
               const kf = arguments[0] === 's-arc-filter_gain';
               const [lo, hi] = [Number(s.min), Number(s.max)];
               const at = (f) => kf ? -7.6 + 0.6 * f : lo + (hi - lo) * (0.2 + 0.15 * f);
               const frame0 = () => new Promise(r => requestAnimationFrame(() => r()));
               // Warm-up: ten moves first (the JIT tiers up, the run-time estimates settle).
               for (let i = 0; i < 10; i++) {
                 s.value = at(0.05 * i);
                 s.dispatchEvent(new Event('input', {bubbles: true}));
                 await frame0(); await frame0();
               }
               await new Promise(r => setTimeout(r, 200));
               performance.clearMeasures('ridelab:update');
               const frame = () => new Promise(r => requestAnimationFrame(() => r()));
               for (let i = 0; i < 100; i++) {
                 s.value = at((i % 20) / 20);
                 s.dispatchEvent(new Event('input', {bubbles: true}));
                 await frame(); await frame();
               }
               const total = window.__latency.map(l => l.total).sort((a, b) => a - b);
               const run = window.__latency.map(l => l.run).sort((a, b) => a - b);
               const draw = window.__latency.map(l => l.draw).sort((a, b) => a - b);
               const q = (a, p) => a[Math.round((a.length - 1) * p)];
               const onPage = window.__latency.filter(l => l.where === 'page').length;
               done({n: total.length, p50: q(total, 0.5), p95: q(total, 0.95), run50: q(run, 0.5), draw50: q(draw, 0.5), onPage});
             })();",
            vec![json!(slider)],
        )
        .await
        .unwrap();
    println!("{browser:?}, {slider}, runs {} ({} on the page): browser loop over {} slider moves: input→redrawn median {:.1} ms, p95 {:.1} ms; WASM ARC run median {:.1} ms; five charts median {:.1} ms",
        if inline { "all on the page" } else { "adaptive" }, v["onPage"], v["n"], v["p50"].as_f64().unwrap(), v["p95"].as_f64().unwrap(), v["run50"].as_f64().unwrap(), v["draw50"].as_f64().unwrap());
    assert!(v["n"].as_u64().unwrap() >= 90);
    c.close().await.unwrap();
}

/// The first-screen benchmark (docs/performance.md):
/// `cargo test --release -p ridelab-tests --test e2e first_screen -- --ignored --nocapture`.
/// A 1920x1080 window opens the app: the time from navigation to its first screen (cards and
/// the five charts drawn with results, the page's `ridelab:first-screen` mark), once cold (a
/// new profile) and then over reloads (the browser's cache warm). `RIDELAB_BROWSER=firefox`
/// for Firefox.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "benchmark: run explicitly"]
async fn first_screen_benchmark() {
    let browser = match std::env::var("RIDELAB_BROWSER").as_deref() {
        Ok("firefox") => Browser::Firefox,
        _ => Browser::Chromium,
    };
    let base = start_app().await;
    let (_driver, c) = start_browser(browser).await;
    viewport(&c, 1920, 1080).await;
    let mut times = Vec::new();
    for i in 0..8 {
        c.goto(&format!("{base}/?n={i}")).await.unwrap();
        wait_for(&c, "return performance.getEntriesByName('ridelab:first-screen').length > 0").await;
        let v = js(
            &c,
            "const at = (n) => performance.getEntriesByName(n)[0]?.startTime ?? NaN;
             const nav = performance.getEntriesByType('navigation')[0];
             return [at('ridelab:first-screen'), at('ridelab:model-loaded'), nav.responseEnd, nav.domContentLoadedEventEnd];",
        )
        .await;
        let f = |k: usize| v[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "{browser:?} load {i} ({}): first screen {:.0} ms (model loaded {:.0} ms, page received {:.0} ms, DOM ready {:.0} ms)",
            if i == 0 { "cold" } else { "warm" },
            f(0),
            f(1),
            f(2),
            f(3)
        );
        times.push(f(0));
    }
    let mut warm = times[1..].to_vec();
    warm.sort_by(f64::total_cmp);
    println!(
        "{browser:?} 1920x1080 first screen: cold {:.0} ms; warm median {:.0} ms, worst {:.0} ms",
        times[0],
        warm[warm.len() / 2],
        warm[warm.len() - 1]
    );
    assert_eq!(errors(&c).await, Vec::<String>::new());
    c.close().await.unwrap();
}

/// The Monte Carlo benchmark (docs/performance.md):
/// `cargo test -p ridelab-tests --test e2e monte_carlo -- --ignored --nocapture`. The Design
/// view's study of case 1 with `RIDELAB_BENCH_SAMPLES` draws (default 1000; every mode), from
/// the click to the report drawn, over a worker a core.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "benchmark: run explicitly"]
async fn monte_carlo_benchmark() {
    let samples: u32 = std::env::var("RIDELAB_BENCH_SAMPLES").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    let base = start_app().await;
    let (_driver, c) = start_browser(Browser::Chromium).await;
    c.goto(&format!("{base}/?view=design")).await.unwrap();
    wait_ready(&c).await;
    for round in 0..2 {
        let v = c
            .execute_async(
                "const done = arguments[arguments.length - 1];
                 const [run, info] = [document.getElementById('mc-run'), document.getElementById('mc-info')];
                 document.getElementById('mc-samples').value = String(arguments[0]);
                 const t0 = performance.now();
                 run.click();
                 const poll = () => run.disabled ? setTimeout(poll, 20) : done([performance.now() - t0, info.textContent, navigator.hardwareConcurrency]);
                 setTimeout(poll, 20);",
                vec![json!(samples)],
            )
            .await
            .unwrap();
        println!(
            "Chromium Monte Carlo, case 1, {samples} draws x 3 modes, {} cores ({}): {:.0} ms; {}",
            v[2],
            if round == 0 { "first: workers start" } else { "again" },
            v[0].as_f64().unwrap(),
            v[1].as_str().unwrap_or_default()
        );
        assert!(v[1].as_str().unwrap().contains(&format!("{samples} samples")), "{v}");
    }
    assert_eq!(errors(&c).await, Vec::<String>::new());
    c.close().await.unwrap();
}
