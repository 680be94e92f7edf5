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
