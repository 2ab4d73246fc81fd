"""Progress lines where stderr is not a terminal; silence with progress=False."""

from soilbin.engine import Particles
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import box_walls
from soilbin.materials import paper_loam


def _sim():
    p = Particles.from_spheres([[0.05, 0.05, 0.02]], 0.004, 2000.0)
    return Simulation(p, paper_loam(), box_walls((0, 0, 0), (0.1, 0.1, 0.1), 1), threads=1)


def test_a_run_without_a_terminal_writes_progress_lines(capsys, monkeypatch):
    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    _sim().run(0.05, label="settling bed")
    lines = [x for x in capsys.readouterr().err.splitlines() if x]
    assert lines and all(x.startswith("soilbin: settling bed: t = ") for x in lines)
    assert "particle-steps/s" in lines[-1] and "ETA" in lines[-1]


def test_quiet_runs_write_nothing(capsys, monkeypatch):
    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    _sim().run(0.05, progress=False)
    assert capsys.readouterr().err == ""


def _run_with_progress(scenario, bed_dir, run_dir):
    from soilbin.progress import task_progress

    _sim().run(0.02, label="tool pass", progress=task_progress())
    return {"draft_force": 1.0}


def _bed_with_progress(bed, bed_dir):
    from soilbin.progress import task_progress

    _sim().run(0.02, label="settling bed", progress=task_progress())


def test_a_study_without_a_terminal_names_each_task_in_its_progress_lines(
    capsys, monkeypatch, tmp_path
):
    from soilbin.studies.runner import run_study
    from soilbin.studies.spec import expand_study

    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    study = expand_study(
        {"base": {"tool": {"depth": 0.2}, "bed": {"seed": 0}}, "axes": {"tool.depth": [0.1, 0.2]}}
    )
    run_study(study, tmp_path, _run_with_progress, _bed_with_progress, scheduler="synchronous")
    lines = capsys.readouterr().err.splitlines()
    bed = [x for x in lines if ": settling bed: t = " in x]
    runs = {x.split(": tool pass")[0] for x in lines if ": tool pass: t = " in x}
    assert bed and all(x.startswith("soilbin: bed ") for x in bed)
    assert runs == {f"soilbin: run {run.id}" for run in study.runs}


def test_a_quiet_study_writes_no_task_lines(capsys, monkeypatch, tmp_path):
    from soilbin.studies.runner import run_study
    from soilbin.studies.spec import expand_study

    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    study = expand_study(
        {"base": {"tool": {"depth": 0.2}, "bed": {"seed": 0}}, "axes": {"tool.depth": [0.1]}}
    )
    run_study(study, tmp_path, _run_with_progress, _bed_with_progress, scheduler="synchronous",
              progress=False)  # fmt: skip
    assert "t = " not in capsys.readouterr().err
