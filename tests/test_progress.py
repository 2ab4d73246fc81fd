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


def test_a_run_that_is_part_of_a_longer_stage_counts_the_stage(capsys, monkeypatch):
    """A pass run in checkpoint segments: the line counts from the segment's start within the
    pass to the pass's end, and the time left is the pass's, not the segment's."""
    import itertools

    from soilbin.engine import simulation

    clock = itertools.count()  # a wall clock that advances 1 s each time it is read
    monkeypatch.setattr(simulation._time, "perf_counter", lambda: float(next(clock)))
    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    _sim().run(0.05, label="tool pass", span=(0.25, 1.0))
    last = [x for x in capsys.readouterr().err.splitlines() if x][-1]
    done = float(last.split("t = ")[1].split(" of ")[0])
    assert " of 1.000 s" in last and 0.29 < done <= 0.30 + 1e-9
    assert f"({100 * done:.0f} %)" in last
    h, m, s = (int(v) for v in last.split("ETA ")[1].split(":"))
    assert 3600 * h + 60 * m + s >= 10  # 0.7 s of the pass left at 0.05 s per >= 1 s


def test_a_stage_that_ends_on_a_condition_says_its_length_and_eta_are_upper_bounds(
    capsys, monkeypatch
):
    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    sim = _sim()
    sim.run_until(lambda s: s.time > 1.0, 0.05, check_interval=0.01, label="settling bed")
    sim.run(0.05, label="relaxing bed")
    lines = [x for x in capsys.readouterr().err.splitlines() if x]
    settling = [x for x in lines if "settling bed" in x]
    relaxing = [x for x in lines if "relaxing bed" in x]
    assert settling and all(" of at most 0.050 s" in x and "ETA at most " in x for x in settling)
    assert relaxing and not any("at most" in x for x in relaxing)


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
