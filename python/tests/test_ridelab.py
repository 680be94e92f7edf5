"""The Python package against the CLI (`ridelab`, the same core): reports equal field by
field, series as NumPy arrays equal to the CLI's, batches in parallel, errors naming fields.
RIDELAB_BIN names the CLI binary (`cargo xtask test` sets it)."""

import json
import os
import subprocess

import numpy as np
import pytest

import ridelab

BIN = os.environ.get("RIDELAB_BIN", "ridelab")


def cli(*args):
    out = subprocess.run([BIN, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def test_the_readme_example_and_the_tables():
    rep = ridelab.run(preset="case1", modes=["none", "arc"])
    red = rep.reductions["arc"]
    assert red["cabin_acc_rms"] < -20, red
    assert ridelab.MODEL_VERSION == rep.model_version
    names = [p["name"] for p in ridelab.presets()]
    assert "case1" in names and "driveway" in names
    assert any(t["path"] == "arc.filter_gain" for t in ridelab.tunables())


def test_a_report_equals_the_clis_field_by_field():
    args = ["--preset", "case2", "--set", "arc.filter_gain=2e-7", "--set", "payload.mass=1000"]
    want = cli("run", *args, "--modes", "none,arc,prc", "--no-series")
    got = ridelab.run(preset="case2", set={"arc.filter_gain": 2e-7, "payload.mass": 1000}).json
    assert got.keys() == want.keys()
    for key in want:
        assert got[key] == want[key], key
    # Bit for bit: the floats round-trip exactly through the JSON.
    assert got["results"]["arc"]["metrics"]["iso_aw"] == want["results"]["arc"]["metrics"]["iso_aw"]


def test_series_are_numpy_arrays_equal_to_the_clis():
    want = cli("run", "--preset", "case1", "--modes", "arc")
    rep = ridelab.run(preset="case1", modes=["arc"])
    cols = rep.series["arc"]
    assert isinstance(cols["cabin_acc"], np.ndarray) and cols["cabin_acc"].dtype == np.float64
    for name, values in want["results"]["arc"]["series"].items():
        assert np.array_equal(cols[name], np.asarray(values, dtype=np.float64)), name
    assert rep.units["cabin_acc"] == "m/s^2"


def test_an_inline_scenario_resolves_over_the_defaults():
    a = ridelab.run({"road": {"speed": 3.0}}, modes=["none"], series=False)
    b = ridelab.run(preset="case1", set={"road.speed": 3.0}, modes=["none"], series=False)
    assert a.scenario["road"]["speed"] == 3.0
    assert a.metrics == b.metrics
    assert a.series == {}


def test_a_batch_runs_in_parallel_and_equals_single_runs():
    variants = [{"arc.filter_gain": g} for g in (5e-8, 1e-7, 1.5e-7, 2e-7)]
    rows = ridelab.batch(variants, modes=["none", "arc"], workers=2, preset="case1")
    assert [(r["variant"], r["mode"]) for r in rows] == [(i, m) for i in range(4) for m in ("none", "arc")]
    for r in rows:
        assert r["error"] is None
        single = ridelab.run(preset="case1", set=variants[r["variant"]], modes=[r["mode"]], series=False)
        assert r["metrics"] == single.metrics[r["mode"]]
    # One worker gives the same rows.
    assert ridelab.batch(variants, modes=["none", "arc"], workers=1, preset="case1") == rows


def test_errors_name_the_field_and_the_rule():
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.run(preset="case1", set={"sim.dt": -1})
    assert e.value.errors[0]["path"] == "set.sim.dt", e.value.errors
    assert e.value.errors[0]["rule"]
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.run(preset="nope")
    assert e.value.errors[0]["path"] == "preset"
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.run(modes=["fast"])
    assert e.value.errors[0]["path"] == "modes"
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.batch([{"arc.filter_gain": 1e-7}, {"tires.nope": 1}], preset="case1")
    assert e.value.errors[0]["path"].startswith("variants[1]"), e.value.errors
    assert isinstance(e.value, ValueError)


def test_every_surface_runs_the_same_modes_when_none_are_named():
    assert ridelab.DEFAULT_MODES == ("none", "arc", "prc")
    rep = ridelab.run(preset="case1", set={"sim.duration": 1.0}, series=False)
    cli_rep = cli("run", "--preset", "case1", "--set", "sim.duration=1", "--no-series")
    assert rep.modes == list(cli_rep["results"]) and set(rep.modes) == set(ridelab.DEFAULT_MODES)
    rows = ridelab.batch([{}], preset="case1", set={"sim.duration": 1.0})
    assert [r["mode"] for r in rows] == list(ridelab.DEFAULT_MODES)


def test_modes_as_a_string_is_refused_clearly():
    for call in (
        lambda: ridelab.run(preset="case1", modes="none"),
        lambda: ridelab.batch([{}], modes="arc"),
    ):
        with pytest.raises(TypeError, match=r"list of mode names.*\['none'\]|list of mode names.*\['arc'\]"):
            call()


def test_a_precharge_in_bar_is_run_and_warned_about():
    with pytest.warns(ridelab.ImplausibleValueWarning, match=r"prc\.precharge = 40"):
        rep = ridelab.run(preset="case1", modes=["prc"], set={"sim.duration": 1.0, "prc.precharge": 40}, series=False)
    assert [w["path"] for w in rep.warnings] == ["prc.precharge"]
    assert "warnings=1" in repr(rep)


def test_a_runs_series_as_a_time_indexed_dataframe():
    pd = pytest.importorskip("pandas")
    rep = ridelab.run(preset="case1", modes=["none", "arc"], set={"sim.duration": 2.0})
    arc = rep.to_dataframe("arc")
    assert arc.index.name == "t" and arc.index[0] == 0.0
    assert np.array_equal(arc["cabin_acc"].to_numpy(), rep.series["arc"]["cabin_acc"])
    both = rep.to_dataframe()
    assert isinstance(both.columns, pd.MultiIndex) and set(both.columns.get_level_values("mode")) == {"none", "arc"}
    assert np.array_equal(both[("none", "boom_angle")].to_numpy(), rep.series["none"]["boom_angle"])
    with pytest.raises(ValueError, match="no series"):
        ridelab.run(preset="case1", set={"sim.duration": 1.0}, series=False).to_dataframe()


def test_a_batch_as_a_dataframe_and_with_progress():
    pd = pytest.importorskip("pandas")
    seen = []
    frame = ridelab.batch(
        sweep=[{"path": "arc.kp", "values": [30.0, 50.0, 70.0]}],
        modes=["none", "arc"],
        preset="case1",
        set={"sim.duration": 1.0},
        as_frame=True,
        progress=lambda done, total: seen.append((done, total)),
    )
    assert isinstance(frame, pd.DataFrame) and len(frame) == 6
    assert {"variant", "mode", "arc.kp", "cabin_acc_rms", "error"} <= set(frame.columns)
    assert list(frame[frame["mode"] == "arc"]["arc.kp"]) == [30.0, 50.0, 70.0]
    assert seen and seen[-1] == (6, 6), seen
    assert all(b[0] >= a[0] for a, b in zip(seen, seen[1:])), "progress only grows"


def test_robust_and_tune_report_progress():
    seen = []
    rep = ridelab.robust({"samples": 8, "seed": 1, "modes": ["arc"]}, preset="case1", set={"sim.duration": 1.0},
                         progress=lambda d, t: seen.append((d, t)))
    assert rep["samples"] == 8 and seen[-1] == (8, 8), seen
    seen.clear()
    spec = {"scenarios": [{"preset": "case1", "set": {"sim.duration": 1.0}}], "tunables": [{"path": "arc.filter_gain"}],
            "objectives": [{"metric": "iso_aw"}], "max_evaluations": 12, "seed": 1}
    result = ridelab.tune(spec, progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == result["evaluations"] and seen[-1][1] == result["planned"], (seen, result["planned"])


def test_ctrl_c_stops_a_long_batch_within_a_second():
    # A child Python runs a batch of a few minutes; SIGINT after it has started; it must
    # exit with KeyboardInterrupt within a second of the signal.
    import signal
    import sys
    import time

    code = (
        "import ridelab, sys\n"
        "print('started', flush=True)\n"
        "try:\n"
        "    ridelab.batch([{'arc.kp': 40 + i * 1e-3} for i in range(20000)], preset='case1', workers=1)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True); sys.exit(3)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "started"
    time.sleep(1.5)  # validating 20 000 variants, then running (minutes)
    assert child.poll() is None, "the batch is still running"
    t0 = time.monotonic()
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=10)
    took = time.monotonic() - t0
    assert child.returncode == 3 and "interrupted" in out, (child.returncode, out)
    assert took < 1.0, f"stopped {took:.2f} s after SIGINT"


def test_a_report_shows_itself_in_a_notebook():
    rep = ridelab.run(preset="case1", set={"sim.duration": 1.0}, series=False)
    page = rep._repr_html_()
    assert "<table>" in page and "arc" in page and "%" in page
    assert "cab RMS" in repr(rep) and "arc" in repr(rep)


def test_the_functions_document_their_parameters_returns_and_raises():
    for f in (ridelab.run, ridelab.batch, ridelab.robust, ridelab.tune, ridelab.expand, ridelab.Report.to_dataframe, ridelab.Plant.step, ridelab.Plant.run):
        doc = f.__doc__ or ""
        for section in ("Parameters\n", "Returns\n", "Raises\n"):
            assert section in doc, f"{f.__name__} lacks {section.strip()}"


def test_the_readmes_install_lines_work_as_written(tmp_path):
    # Each `pip install` line of the README (and of the examples' docstrings), run by a shell
    # from the repository's root as written, but into a scratch folder, without dependencies,
    # and with the test build's wheel folder for the release one (`cargo xtask test` builds
    # target/wheels/test; the release wheel's folder has the same layout).
    import pathlib
    import re
    import sys

    root = pathlib.Path(__file__).resolve().parents[2]
    texts = [root / "README.md", root / "docs" / "scaling.md", *sorted((root / "python" / "examples").glob("*.py"))]
    lines = [
        m.group(1).split("  #")[0].strip()
        for path in texts
        for m in re.finditer(r"pip install ([^\n`]*)", path.read_text())
        if "target/wheels" in m.group(1)
    ]
    assert len(lines) >= 3, lines
    for args in lines:
        args = args.replace("target/wheels/release/", "target/wheels/test/").replace(" matplotlib", "")
        cmd = f"{sys.executable} -m pip install --quiet --no-deps --disable-pip-version-check --target {tmp_path / 'site'} {args}"
        done = subprocess.run(["bash", "-c", cmd], cwd=root, capture_output=True, text=True)
        assert done.returncode == 0, f"`pip install {args}` fails as written:\n{done.stderr}"


def test_progress_true_without_tqdm_prints_a_line(capsys):
    try:
        import tqdm  # noqa: F401
        pytest.skip("tqdm is installed: it draws the bar")
    except ImportError:
        pass
    ridelab.batch([{}], modes=["none"], preset="case1", set={"sim.duration": 1.0}, progress=True)
    err = capsys.readouterr().err
    assert "batch: 1 of 1" in err, err


def test_a_plant_stepped_by_its_built_in_arc_is_arcs_run_and_a_closed_valve_is_no_control():
    arc = ridelab.Plant(preset="case1", mode="arc")
    while arc.step(0.0) is not None:
        pass
    want = ridelab.run(preset="case1", modes=["arc"])
    got = arc.report()
    assert got.metrics["arc"] == want.metrics["arc"]
    assert np.array_equal(got.series["arc"]["cabin_acc"], want.series["arc"]["cabin_acc"])
    closed = ridelab.Plant(preset="case1").run(lambda s: 0.0)
    assert closed.metrics["external"] == ridelab.run(preset="case1", modes=["none"], series=False).metrics["none"]


def test_a_controller_of_ones_own_in_the_loop_and_its_limits():
    plant = ridelab.Plant(preset="case1", set={"sim.duration": 4.0})
    first = plant.sample
    assert first["t"] == 0.0 and set(first) >= {"p_a", "p_b", "pressure_load", "boom_angle_rad", "cabin_acc", "tire_force_front"}
    assert plant.samples == 2001 and plant.sample_time == 0.002 and plant.command_limit == 10.0
    with pytest.raises(ridelab.ScenarioError, match="command"):
        plant.step(float("nan"))
    with pytest.raises(ridelab.ScenarioError):
        plant.step(12.0)
    assert plant.stepped == 0, "a refused command steps nothing"
    # A proportional feedback on the load pressure's change (5e-7 V/Pa; past about 1e-6 the
    # loop goes unstable): it lowers the load pressure's and the cab's RMS.
    p0 = first["pressure_load"]
    rep = plant.run(lambda s: max(-10.0, min(10.0, 5e-7 * (s["pressure_load"] - p0))))
    assert plant.ended and plant.stepped == plant.samples == 2001, "a command at every sample, the last's too"
    assert rep.metrics["external"]["pressure_load_rms"] < ridelab.run(preset="case1", modes=["none"], set={"sim.duration": 4.0}, series=False).metrics["none"]["pressure_load_rms"]
    assert rep.series["external"]["valve_cmd"].any()
    with pytest.raises(RuntimeError, match="ended"):
        plant.step(0.0)
    with pytest.raises(RuntimeError, match="not ended"):
        ridelab.Plant(preset="case1").report()


def test_the_own_controller_example_runs_and_its_controller_acts():
    # python/examples/own_controller.py as a user runs it: a table of the four on case 1 and
    # case 2; its boom damper lowers the cab's RMS against no control.
    import pathlib
    import sys

    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "own_controller.py"
    done = subprocess.run([sys.executable, str(example)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    for preset in ("case1", "case2"):
        lines = [l for l in done.stdout.splitlines() if "|" in l]
        assert any(l.startswith(f"{preset}:") for l in lines)
    sys.path.insert(0, str(example.parent))
    import own_controller

    reports = own_controller.compare("case1")
    own = reports["own"].metrics["external"]["cabin_acc_rms"]
    none = reports["built-in"].metrics["none"]["cabin_acc_rms"]
    assert own < 0.95 * none, (own, none)


def test_a_plant_closed_by_arc_re_stated_in_python_is_arcs_run_bit_for_bit():
    # tests/fmu/arc.py (the thesis's ARC in Python, as a controller developer would write it)
    # closing ridelab.Plant's loop from outside: ARC's run, to the bit.
    import pathlib
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "tests" / "fmu"))
    from arc import Arc

    for preset in ("case1", "case2"):
        want = ridelab.run(preset=preset, modes=["arc"])
        plant = ridelab.Plant(preset=preset)
        first = plant.sample
        s = want.scenario
        arc = Arc(s["arc"], s["valve"]["command_limit"], first["pressure_load"], first["boom_angle_rad"])
        got = plant.run(lambda x: arc.step(x["pressure_load"], x["boom_angle_rad"]))
        assert got.metrics["external"] == want.metrics["arc"], preset
        assert np.array_equal(got.series["external"]["cabin_acc"], want.series["arc"]["cabin_acc"]), preset
