"""A harness's workflow through the Python client generated from the served OpenAPI document.

Run by the API test `a_client_generated_from_the_document_runs_the_whole_workflow` (cargo xtask
test): openapi-python-client 0.29.1 generates `ridelab_api_client` from /api/openapi.json, then
this script drives a server with it: scenario create, update, stale update (409), run, batch with
server-sent progress and CSV, tuning, calibration, cancel. Every call goes through the generated
functions and models; a response the generator did not type would come back as None.

Usage: python workflow.py BASE_URL
"""

import sys

from ridelab_api_client import Client
from ridelab_api_client.api.batches import create_batch, get_batch, get_batch_results_csv, stream_batch_events
from ridelab_api_client.api.calibrations import create_calibration, get_calibration
from ridelab_api_client.api.meta import get_health, list_presets
from ridelab_api_client.api.runs import run
from ridelab_api_client.api.scenarios import create_scenario, get_scenario, update_scenario
from ridelab_api_client.api.tunings import cancel_tuning, create_tuning, get_tuning
from ridelab_api_client.models import (
    Batch,
    BatchAccepted,
    BatchRequest,
    BatchRequestVariantsType0Item,
    Calibration,
    CalibrationAccepted,
    CalibrationRequest,
    Cancelling,
    CreateScenario,
    Health,
    MeasuredRunSpec,
    Mode,
    Parameter,
    Problem,
    Report,
    Revision,
    RunRequest,
    Scenario,
    ScenarioSummary,
    Tuning,
    TuningAccepted,
    TuningRequest,
    UpdateScenario,
)
from ridelab_api_client.types import Response


def expect(cond, what):
    if not cond:
        raise SystemExit(f"workflow: {what}")


def until_ended(get, id_, client):
    import time

    for _ in range(600):
        job = get.sync(id_, client=client)
        expect(job is not None and not isinstance(job, Problem), f"reading job {id_}: {job}")
        if job.status.value not in ("queued", "running"):
            return job
        time.sleep(0.1)
    raise SystemExit(f"workflow: job {id_} did not end")


def events(text):
    """The server-sent events of a finished stream: (event, id, data) each."""
    import json

    out = []
    for block in text.strip().split("\n\n"):
        fields = {}
        for line in block.splitlines():
            key, _, value = line.partition(":")
            fields[key] = value.lstrip(" ")
        if "data" in fields:
            out.append((fields.get("event", "message"), fields.get("id"), json.loads(fields["data"])))
    return out


def main(base):
    client = Client(base_url=base, timeout=120.0, raise_on_unexpected_status=True)

    health = get_health.sync(client=client)
    expect(isinstance(health, Health) and health.status.value == "ok", f"health: {health}")
    presets = list_presets.sync(client=client)
    expect(any(p.name == "case1" for p in presets), "the presets list case1")

    # A scenario: created, revised, a stale revision refused (409), read back.
    partial = Scenario.from_dict({"sim": {"duration": 2.0}, "road": {"speed": 2.5}})
    made = create_scenario.sync(client=client, body=CreateScenario(name="workflow", scenario=partial))
    expect(isinstance(made, ScenarioSummary) and made.revision == 1, f"create: {made}")
    revised = update_scenario.sync(
        made.id,
        client=client,
        body=UpdateScenario(revision=1, scenario=Scenario.from_dict({"sim": {"duration": 3.0}})),
    )
    expect(isinstance(revised, ScenarioSummary) and revised.revision == 2, f"update: {revised}")
    stale: Response = update_scenario.sync_detailed(
        made.id, client=client, body=UpdateScenario(revision=1, scenario=partial)
    )
    expect(stale.status_code == 409 and isinstance(stale.parsed, Problem), f"stale update: {stale.status_code}")
    expect(stale.parsed.latest_revision == 2, f"the 409 names the latest revision: {stale.parsed}")
    latest = get_scenario.sync(made.id, client=client)
    expect(isinstance(latest, Revision) and latest.revision == 2, f"read: {latest}")
    expect(latest.scenario.sim.duration == 3.0, "the stored revision is the update")

    # A run of the stored scenario: a typed report with every mode's metrics.
    report = run.sync(
        client=client,
        body=RunRequest(scenario_id=made.id, modes=[Mode.NONE, Mode.ARC, Mode.PRC], series=False),
    )
    expect(isinstance(report, Report), f"run: {report}")
    arc = report.results["arc"].metrics
    expect(arc.cabin_acc_rms > 0.0, f"ARC's cab acceleration: {arc.cabin_acc_rms}")
    expect(set(report.results.additional_properties) == {"none", "arc", "prc"}, "all three modes ran")

    # A batch: accepted, watched over server-sent events to its end, its CSV read.
    variants = [BatchRequestVariantsType0Item.from_dict({"arc.kp": kp}) for kp in (40.0, 53.6, 70.0)]
    accepted = create_batch.sync(
        client=client,
        body=BatchRequest(preset="case1", variants=variants, modes=[Mode.ARC]),
    )
    expect(isinstance(accepted, BatchAccepted) and accepted.total == 3, f"batch: {accepted}")
    stream = stream_batch_events.sync(accepted.id, client=client)
    seen = events(stream)
    expect(seen and seen[-1][0] == "end", f"the stream ends with `end`: {seen[-3:]}")
    expect(all(i is not None for _, i, _ in seen), "every event has an id")
    batch = get_batch.sync(accepted.id, client=client)
    expect(isinstance(batch, Batch) and batch.status.value == "done", f"batch: {batch}")
    expect(len(batch.rows) == 3 and all(r.metrics.cabin_acc_rms > 0 for r in batch.rows), "three rows")
    csv = get_batch_results_csv.sync(accepted.id, client=client)
    expect(csv.count("\n") >= 4 and csv.startswith("variant"), f"CSV: {csv[:200]}")

    # A tuning: to its end, a front; another cancelled while it runs.
    small = TuningRequest.from_dict(
        {
            "scenarios": [{"preset": "case1", "set": {"sim.duration": 3.0}}],
            "tunables": [{"path": "arc.filter_gain"}],
            "objectives": [{"metric": "iso_aw"}],
            "max_evaluations": 12,
            "seed": 1,
        }
    )
    tuning = create_tuning.sync(client=client, body=small)
    expect(isinstance(tuning, TuningAccepted), f"tuning: {tuning}")
    done = until_ended(get_tuning, tuning.id, client)
    expect(isinstance(done, Tuning) and done.status.value == "done", f"tuning ended: {done.status}")
    expect(len(done.result.front) >= 1 and done.result.evaluations <= 12, "a front within the budget")
    expect(done.request.seed == 1, "the stored request is typed")

    big = TuningRequest.from_dict({**small.to_dict(), "max_evaluations": 2000})
    long = create_tuning.sync(client=client, body=big)
    cancelled = cancel_tuning.sync(long.id, client=client)
    expect(isinstance(cancelled, Cancelling), f"cancel: {cancelled}")
    ended = until_ended(get_tuning, long.id, client)
    expect(ended.status.value == "cancelled", f"the cancelled tuning ends cancelled: {ended.status}")

    # A calibration of the tires' damping on a run the server itself made.
    truth = run.sync(
        client=client,
        body=RunRequest.from_dict(
            {"preset": "case1", "set": {"sim.duration": 3.0, "tires.vertical_damping": 6000.0}, "modes": ["none"]}
        ),
    )
    series = truth.results["none"].series
    rows = "\n".join(f"{t},{a}" for t, a in zip(series.t, series.cabin_acc))
    spec = CalibrationRequest(
        preset="case1",
        parameters=[Parameter(path="tires.vertical_damping", min_=1000.0, max_=15000.0)],
        runs=[MeasuredRunSpec(csv="t,cabin_acc\n" + rows + "\n")],
        max_evaluations=40,
    )
    cal = create_calibration.sync(client=client, body=spec)
    expect(isinstance(cal, CalibrationAccepted), f"calibration: {cal}")
    fitted = until_ended(get_calibration, cal.id, client)
    expect(isinstance(fitted, Calibration) and fitted.status.value == "done", f"calibration: {fitted.status}")
    value = fitted.result.estimates[0].value
    expect(abs(value - 6000.0) < 60.0, f"the damping recovered: {value}")
    print("workflow: every step passed")


if __name__ == "__main__":
    main(sys.argv[1])
