import json
import sqlite3

import numpy as np
import pytest
import studies_toy_functions as toy

from soilbin.errors import InputError
from soilbin.studies.runner import StudyOutcome, run_study
from soilbin.studies.spec import expand_study, scenario_study
from soilbin.studies.store import ResultsStore

BASE = {
    "tool": {"kind": "bioinspired", "rake_angle_deg": 35, "depth": 0.25, "speed": 1.34},
    "bed": {"seed": 1, "length": 0.5, "width": 0.3, "depth": 0.25, "particle_diameter": 0.025},
}


def make_study(kinds=("bioinspired", "conventional"), depths=(0.1, 0.2), seeds=(1, 2)):
    axes = {"tool.kind": list(kinds), "tool.depth": list(depths), "seeds": list(seeds)}
    return expand_study({"base": BASE, "axes": axes})


def run_synchronously(study, out, run_function=toy.run_scenario, bed=toy.prepare_bed):
    return run_study(study, out, run_function, bed, scheduler="synchronous", progress=False)


def statuses(out):
    with ResultsStore(out) as store:
        return store.run_statuses()


def metric_rows(out):
    with sqlite3.connect(out / "study.sqlite") as con:
        return con.execute("select run_id, metric, value from metrics").fetchall()


def test_a_study_runs_every_run_and_indexes_parameters_status_timings_metrics(tmp_path):
    study = make_study()
    outcome = run_synchronously(study, tmp_path)
    assert outcome == StudyOutcome(total=8, skipped=0, recovered=0, done=8, failed=0)
    with ResultsStore(tmp_path) as store:
        runs = store.runs_frame()
    assert set(runs["status"]) == {"done"}
    assert (runs["duration_s"] >= 0).all() and runs["started"].notna().all()
    assert list(runs["tool.depth"]) == [r.parameters["tool.depth"] for r in study.runs]
    assert list(runs["bed.seed"]) == [r.parameters["bed.seed"] for r in study.runs]
    rows = {(run_id, metric): value for run_id, metric, value in metric_rows(tmp_path)}
    for run in study.runs:
        assert rows[(run.id, "draft_force")] == toy.draft_force_of(run.scenario)
        assert rows[(run.id, "furrow.width")] == pytest.approx(2 * run.parameters["tool.depth"])
        folder = tmp_path / "runs" / run.id
        assert (folder / "forces.csv").exists()
        assert json.loads((folder / "metrics.json").read_text())["label"] == "toy"
        assert json.loads((folder / "run.json").read_text())["name"] == run.name
    assert len(rows) == 8 * 2  # the text metric is kept in the JSON only


def test_shared_beds_are_prepared_once_and_reused_on_a_later_invocation(tmp_path):
    study = make_study(seeds=(1, 2, 3))
    run_synchronously(study, tmp_path)
    assert sorted(toy.log_lines(tmp_path, toy.PREPARED_LOG)) == ["1", "2", "3"]
    (tmp_path / "runs" / study.runs[0].id / "metrics.json").unlink()  # one run to do again
    outcome = run_synchronously(study, tmp_path)
    assert (outcome.done, outcome.skipped) == (1, 11)
    assert len(toy.log_lines(tmp_path, toy.PREPARED_LOG)) == 3
    with ResultsStore(tmp_path) as store:
        assert set(store.beds_frame()["status"]) == {"done"}


def test_a_failed_run_is_recorded_and_the_others_finish(tmp_path):
    study = make_study(kinds=("bioinspired", "broken"), depths=(0.1,), seeds=(1, 2))
    outcome = run_synchronously(study, tmp_path)
    assert (outcome.done, outcome.failed, outcome.ok) == (2, 2, False)
    with ResultsStore(tmp_path) as store:
        runs = store.runs_frame()
    failed = runs[runs["tool.kind"] == "broken"]
    assert set(failed["status"]) == {"failed"}
    assert all("RuntimeError: share snapped" in text for text in failed["error"])
    assert set(runs.loc[runs["tool.kind"] == "bioinspired", "status"]) == {"done"}
    failed_id = failed["id"].iloc[0]
    assert "share snapped" in (tmp_path / "runs" / f"{failed_id}.failed" / "error.txt").read_text()
    assert not (tmp_path / "runs" / failed_id).exists()
    # failed runs are retried by the next invocation
    again = run_synchronously(study, tmp_path)
    assert (again.skipped, again.failed) == (2, 2)


def test_a_bed_that_cannot_be_prepared_fails_only_its_runs(tmp_path):
    study = make_study(kinds=("bioinspired",), depths=(0.1, 0.2), seeds=(-1, 1))
    outcome = run_synchronously(study, tmp_path)
    assert (outcome.done, outcome.failed) == (2, 2)
    with ResultsStore(tmp_path) as store:
        runs = store.runs_frame()
        beds = store.beds_frame()
    bad = runs[runs["bed.seed"] == -1]
    assert all("could not be prepared" in e and "negative seed" in e for e in bad["error"])
    assert sorted(beds["status"]) == ["done", "failed"]


def interrupted_at(count):
    """A run function that writes half a file into its folder and is interrupted (Ctrl-C) in
    its *count*-th call."""
    calls = []

    def run(scenario, bed_dir, run_dir):
        calls.append(scenario)
        if len(calls) == count:
            (run_dir / "half_written.csv").write_text("time\n")
            raise KeyboardInterrupt
        return toy.run_scenario(scenario, bed_dir, run_dir)

    return run


def run_again_noting_resumes(study, folder):
    """Run *study* into *folder* again; return the outcome and, per run, whether it found the
    half-written file of :func:`interrupted_at`."""
    resumed = []

    def run(scenario, bed_dir, run_dir):
        resumed.append((run_dir / "half_written.csv").exists())
        return toy.run_scenario(scenario, bed_dir, run_dir)

    return run_synchronously(study, folder, run), resumed


def test_an_interrupted_study_finishes_when_run_again_without_duplicates(tmp_path):
    study = make_study()
    with pytest.raises(KeyboardInterrupt):
        run_synchronously(study, tmp_path, interrupted_at(3))
    before = statuses(tmp_path)
    assert sorted(before.values()) == ["done"] * 2 + ["pending"] * 5 + ["running"]
    assert list((tmp_path / "runs").glob(".*.partial"))
    outcome, resumed = run_again_noting_resumes(study, tmp_path)
    assert resumed[0]  # the interrupted run continued in the folder it had left
    assert outcome == StudyOutcome(total=8, skipped=2, recovered=0, done=6, failed=0)
    assert set(statuses(tmp_path).values()) == {"done"}
    assert len(toy.log_lines(tmp_path, toy.CALLS_LOG)) == 8  # each run completed exactly once
    rows = metric_rows(tmp_path)
    assert len(rows) == len({(r, m) for r, m, _ in rows}) == 8 * 2
    assert not list((tmp_path / "runs").glob(".*.partial"))
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == sorted(r.id for r in study.runs)


def test_a_result_written_to_its_folder_but_missed_by_the_store_is_recovered(tmp_path):
    study = make_study()
    run_synchronously(study, tmp_path)
    lost = study.runs[5].id
    with sqlite3.connect(tmp_path / "study.sqlite") as con:  # killed between rename and record
        con.execute("update runs set status = 'running', metrics = null where id = ?", (lost,))
        con.execute("delete from metrics where run_id = ?", (lost,))
    outcome = run_synchronously(study, tmp_path)
    assert (outcome.skipped, outcome.recovered, outcome.done) == (7, 1, 0)
    assert len(toy.log_lines(tmp_path, toy.CALLS_LOG)) == 8
    assert statuses(tmp_path)[lost] == "done"
    assert len(metric_rows(tmp_path)) == 16


def test_a_done_run_whose_folder_is_gone_is_run_again(tmp_path):
    study = make_study(kinds=("bioinspired",), depths=(0.1,), seeds=(1, 2))
    run_synchronously(study, tmp_path)
    (tmp_path / "runs" / study.runs[1].id / "metrics.json").unlink()
    outcome = run_synchronously(study, tmp_path)
    assert (outcome.skipped, outcome.done) == (1, 1)


def test_runs_dropped_from_the_study_file_are_kept_but_not_current(tmp_path):
    run_synchronously(make_study(seeds=(1, 2)), tmp_path)
    smaller = make_study(seeds=(1,))
    outcome = run_synchronously(smaller, tmp_path)
    assert (outcome.total, outcome.skipped) == (4, 4)
    with ResultsStore(tmp_path) as store:
        assert len(store.runs_frame()) == 4
        assert len(store.runs_frame(current_only=False)) == 8


def test_the_local_dask_cluster_runs_the_study_on_two_workers(tmp_path):
    study = make_study(kinds=("bioinspired", "broken"), depths=(0.1,), seeds=(1, 2))
    outcome = run_study(
        study, tmp_path, toy.run_scenario, toy.prepare_bed, workers=2, progress=False
    )
    assert (outcome.done, outcome.failed) == (2, 2)
    assert sorted(toy.log_lines(tmp_path, toy.PREPARED_LOG)) == ["1", "2"]
    with ResultsStore(tmp_path) as store:
        runs = store.runs_frame()
    assert set(runs.loc[runs["tool.kind"] == "bioinspired", "status"]) == {"done"}
    assert runs["started"].notna().all() and (runs["attempts"] == 1).all()


def test_on_one_worker_a_run_with_a_checkpoint_to_resume_goes_first(tmp_path):
    """A resumed study finishes the pass an interruption left half done before it starts the
    others (then in the study's order), rather than at the scheduler's whim."""
    study = make_study(kinds=("bioinspired",), depths=(0.1, 0.2, 0.3), seeds=(1,))
    interrupted = study.runs[2]
    (tmp_path / "runs" / f".partial-{interrupted.id}").mkdir(parents=True)
    (tmp_path / "runs" / f".partial-{interrupted.id}" / "checkpoint.h5").touch()
    outcome = run_study(
        study, tmp_path, toy.run_scenario, toy.prepare_bed, workers=1, progress=False
    )
    assert outcome.done == 3
    assert toy.log_lines(tmp_path, toy.CALLS_LOG) == [
        "bioinspired 0.3",
        "bioinspired 0.1",
        "bioinspired 0.2",
    ]


def test_a_refusal_on_a_dask_worker_is_handed_back_with_its_fields(tmp_path):
    study = make_study(kinds=("bioinspired", "refused"), depths=(0.1,), seeds=(1,))
    outcome = run_study(
        study, tmp_path, toy.run_scenario, toy.prepare_bed, workers=2, progress=False
    )
    assert (outcome.done, outcome.failed) == (1, 1)
    (refusal,) = outcome.refused.values()
    assert (refusal.field, refusal.value) == ("tool.kind", "refused")


def test_bad_runner_and_execution_options_raise_input_error(tmp_path):
    study = make_study()
    with pytest.raises(InputError) as caught:
        run_study(
            study, tmp_path, "soilbin.no_such_module:run", toy.prepare_bed, scheduler="synchronous"
        )
    assert caught.value.field == "runner"
    with pytest.raises(InputError) as caught:
        run_study(
            study,
            tmp_path,
            toy.run_scenario,
            "studies_toy_functions:no_such_function",
            scheduler="synchronous",
        )
    assert caught.value.field == "bed_preparer"
    with pytest.raises(InputError) as caught:
        run_study(
            study,
            tmp_path,
            toy.run_scenario,
            toy.prepare_bed,
            workers=2,
            scheduler="tcp://127.0.0.1:8786",
        )
    assert caught.value.field == "workers"
    with pytest.raises(InputError, match="positive"):
        run_study(study, tmp_path, toy.run_scenario, toy.prepare_bed, workers=0)


def test_numpy_metrics_are_stored_as_numbers_and_unserialisable_ones_fail_the_run(tmp_path):
    study = make_study(kinds=("bioinspired",), depths=(0.1,), seeds=(1, 2))

    def numpy_metrics(scenario, bed_dir, run_dir):
        if scenario["bed"]["seed"] == 2:
            return {"draft_force": object()}
        return {"draft_force": np.float32(95.5), "profile": np.array([0.0, 0.01])}

    outcome = run_synchronously(study, tmp_path, numpy_metrics)
    assert (outcome.done, outcome.failed) == (1, 1)
    assert metric_rows(tmp_path) == [(study.runs[0].id, "draft_force", 95.5)]
    with ResultsStore(tmp_path) as store:
        runs = store.runs_frame()
    assert json.loads(runs["metrics"].iloc[0])["profile"] == [0.0, 0.01]
    assert "not JSON-serialisable" in runs["error"].iloc[1]


def test_a_run_function_returning_no_dict_fails_that_run(tmp_path):
    study = make_study(kinds=("bioinspired",), depths=(0.1,), seeds=(1,))
    outcome = run_synchronously(study, tmp_path, lambda scenario, bed_dir, run_dir: 834.0)
    assert outcome.failed == 1
    with ResultsStore(tmp_path) as store:
        assert "returned float, not a dict" in store.runs_frame()["error"].iloc[0]


def _bed_with_report(bed, bed_dir):
    toy.prepare_bed(bed, bed_dir)
    (bed_dir / "bed.json").write_text(json.dumps({"particles_kept": 1234}))


def test_a_bed_report_written_by_the_preparer_is_kept_in_the_bed_record(tmp_path):
    study = make_study(kinds=("bioinspired",), depths=(0.1,), seeds=(1,))
    run_synchronously(study, tmp_path, bed=_bed_with_report)
    (bed_id,) = study.beds
    record = json.loads((tmp_path / "beds" / bed_id / "bed.json").read_text())
    assert record["id"] == bed_id and record["parameters"] == study.beds[bed_id].parameters
    assert record["report"] == {"particles_kept": 1234}


def _weigh(scenario, bed_dir, run_dir):
    """A run without a bed: refuses a negative mass, else returns its weight (N)."""
    assert bed_dir is None
    if scenario["mass"] < 0:
        raise InputError("mass", scenario["mass"], ">= 0")
    return {"weight": 9.81 * scenario["mass"]}


def test_a_study_without_beds_runs_its_scenarios_and_hands_back_refusals(tmp_path):
    study = scenario_study("weighing", [("light", {"mass": 1.0}), ("bad", {"mass": -1.0}),
                                        ("heavy", {"mass": 2.0})], "m:unused")  # fmt: skip
    outcome = run_study(study, tmp_path, _weigh, scheduler="synchronous", progress=False)
    assert (outcome.done, outcome.failed) == (2, 1)
    bad = study.runs[1].id
    assert list(outcome.refused) == [bad] and outcome.refused[bad].field == "mass"
    assert not (tmp_path / "beds").exists()
    with ResultsStore(tmp_path) as store:
        runs = store.runs_frame()
    assert runs["bed_id"].isna().all()
    assert json.loads(runs["metrics"].iloc[2]) == {"weight": 9.81 * 2.0}
    again = run_study(study, tmp_path, _weigh, scheduler="synchronous", progress=False)
    assert (again.skipped, again.failed, list(again.refused)) == (2, 1, [bad])


def test_a_run_kept_in_the_older_partial_folder_layout_is_resumed_too(tmp_path):
    study = make_study()
    with pytest.raises(KeyboardInterrupt):
        run_synchronously(study, tmp_path, interrupted_at(2))
    (kept,) = (tmp_path / "runs").glob(".*.partial")
    run_id = kept.name[1 : -len(".partial")]
    kept.rename(kept.parent / f".partial-{run_id}")  # as soilbin kept it before the RunFolder
    _, resumed = run_again_noting_resumes(study, tmp_path)
    assert resumed[0]
    assert not [p for p in (tmp_path / "runs").iterdir() if p.name.startswith(".")]
