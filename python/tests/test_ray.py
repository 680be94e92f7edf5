"""ridelab.ray on a real local Ray cluster (two CPUs, started here): the same rows as the
server's batch for the same spec (over HTTP, `ridelab serve`), and as ridelab.batch; chunking,
progress, and errors naming the batch's variant before any task runs.
RIDELAB_BIN names the CLI binary (`cargo xtask test` sets it)."""

import json
import os
import socket
import subprocess
import time
import urllib.request

import pytest

ray = pytest.importorskip("ray")
import ridelab  # noqa: E402
import ridelab.ray  # noqa: E402

BIN = os.environ.get("RIDELAB_BIN", "ridelab")

SPEC = {
    "preset": "case1",
    "set": {"sim.duration": 3.0},
    "sweep": [
        {"path": "payload.mass", "values": [0, 2250, 4500]},
        {"path": "arc.filter_gain", "range": {"start": 1e-7, "stop": 3e-7, "steps": 3, "log": True}},
    ],
    "modes": ["none", "arc"],
}


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def http(port, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method)
    req.add_header("content-type", "application/json")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("server")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [BIN, "serve", "--bind", f"127.0.0.1:{port}", "--db", str(d / "ridelab.db"), "--web", str(d)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(200):
            try:
                http(port, "GET", "/api/presets")
                break
            except OSError:
                time.sleep(0.05)
        yield port
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def server_batch(port, spec):
    b = http(port, "POST", "/api/batches", spec)
    for _ in range(600):
        st = http(port, "GET", f"/api/batches/{b['id']}")
        if "rows" in st:
            assert st["status"] == "done", st["status"]
            return st
        time.sleep(0.05)
    raise AssertionError("the server's batch did not finish")


def test_the_ray_batch_equals_the_servers_for_the_same_spec(cluster, server):
    heard = []
    table = ridelab.ray.batch(SPEC, chunk_size=4, progress=lambda d, t: heard.append((d, t)))
    want = server_batch(server, SPEC)
    assert len(table) == len(want["rows"]) == 9 * 2
    # Three tasks of 4, 4 and 1 variants, each heard as it finished; the last hears all runs.
    assert len(heard) == 3 and heard[-1] == (18, 18) and sorted(heard) == heard
    # The server lists a variant's modes by name; the table in the order asked for.
    got_by = {(r["variant"], r["mode"]): r for r in table.to_dict("records")}
    assert list(table["mode"][:2]) == ["none", "arc"]
    for row in want["rows"]:
        got = got_by[(row["variant"], row["mode"])]
        assert got["payload.mass"] == row["overrides"]["payload.mass"]
        assert got["arc.filter_gain"] == row["overrides"]["arc.filter_gain"]
        assert row["error"] is None and got["error"] is None
        for name, value in row["metrics"].items():
            assert got[name] == value, (row["variant"], row["mode"], name)  # bit for bit


def test_the_ray_batch_equals_ridelab_batch_and_names_bad_variants(cluster):
    spec = {"preset": "case2", "set": {"sim.duration": 2.0}, "variants": [{"payload.mass": m} for m in range(0, 4500, 500)]}
    table = ridelab.ray.batch(spec, progress=lambda d, t: None)
    local = ridelab.batch(spec["variants"], preset="case2", set=spec["set"])
    assert [(r["variant"], r["mode"]) for r in local] == list(zip(table["variant"], table["mode"]))
    for got, row in zip(table.to_dict("records"), local):
        assert got["cabin_acc_rms"] == row["metrics"]["cabin_acc_rms"]
        assert got["iso_aw"] == row["metrics"]["iso_aw"]
    bad = dict(spec, variants=spec["variants"] + [{"payload.mass": -1}])
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.ray.batch(bad)
    assert e.value.errors[0]["path"].startswith("variants[9].payload.mass"), e.value.errors
    # Modes as the API takes them: each once, in order.
    twice = ridelab.ray.batch(dict(spec, modes=["arc", "arc"]), progress=lambda d, t: None)
    assert list(twice["mode"]) == ["arc"] * 9
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.ray.batch(dict(spec, scenario_id=3))
    assert e.value.errors[0]["path"] == "scenario_id"


def test_chunks_are_multiples_of_the_lanes():
    assert ridelab.ray.chunks_for(10_000, 2) == 1024
    assert ridelab.ray.chunks_for(100, 2) == 16
    assert ridelab.ray.chunks_for(3, 8) == 4


ROBUST = {"preset": "case1", "set": {"sim.duration": 2.0}, "samples": 10, "seed": 5, "modes": ["none", "arc"]}


def test_a_monte_carlo_study_on_ray_equals_the_servers_and_the_local_one(cluster, server):
    heard = []
    got = ridelab.ray.robust(ROBUST, chunk_size=4, progress=lambda d, t: heard.append((d, t)))
    assert heard[-1] == (10, 10) and len(heard) == 3
    want = http(server, "POST", "/api/robustness", ROBUST)
    assert got == want  # every spread and share, bit for bit
    local = ridelab.robust({k: ROBUST[k] for k in ("samples", "seed", "modes")}, preset="case1", set=ROBUST["set"])
    assert local == want
    assert got["metrics"]["arc"]["cabin_acc_rms"]["sd"] > 0, "the draws spread the result"
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.ray.robust(dict(ROBUST, samples=0))
    assert e.value.errors[0]["path"] == "samples", e.value.errors
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.ray.robust({"preset": "case1"})
    assert "samples" in str(e.value), e.value


TUNE = {
    "scenarios": [{"preset": "case1", "set": {"sim.duration": 2.0}}],
    "tunables": [{"path": "arc.filter_gain"}, {"path": "arc.lowering_gain"}],
    "objectives": [{"metric": "iso_aw"}, {"metric": "pressure_load_rms"}],
    "divisions": 2,
    "restarts": 1,
    "max_evaluations": 37,
    "seed": 3,
}


def test_a_tuning_on_ray_in_islands_and_in_one(cluster):
    # One island holding every direction is the tuning itself, bit for bit.
    whole = ridelab.tune(TUNE, workers=2)
    one = ridelab.ray.tune(TUNE, directions_per_task=3, progress=lambda d, t: None)
    assert one == whole
    # Three islands of one direction: each ran as it runs here, and their fronts merged.
    heard = []
    split = ridelab.ray.tune(TUNE, cpus_per_task=1, progress=lambda d, t: heard.append((d, t)))
    assert len(heard) == 3 and heard[-1] == (3, 3)
    parts = [json.loads(ridelab._native.tune(json.dumps(TUNE), [k], 1)) for k in range(3)]
    assert split == json.loads(ridelab._native.tune_merge(json.dumps(parts)))
    assert split["directions"] == 3 and split["evaluations"] == sum(p["evaluations"] for p in parts)
    front = split["front"]
    assert front and all(p["feasible"] for p in front)
    for a in front:
        for b in front:
            worse = all(x >= y for x, y in zip(a["objectives"], b["objectives"]))
            assert a is b or not (worse and a["objectives"] != b["objectives"]), "the front is non-dominated"
    with pytest.raises(ridelab.ScenarioError) as e:
        ridelab.ray.tune(dict(TUNE, tunables=[{"path": "no.such"}]))
    assert e.value.errors[0]["path"].startswith("tunables[0]"), e.value.errors
