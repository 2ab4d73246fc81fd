import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from soilbin.cli import main
from soilbin.errors import InputError
from soilbin.field.loadcells import (
    analyze_draft,
    analyze_draft_file,
    compute_net_draft,
    find_steady_window,
)

EXAMPLE = Path(__file__).parents[2] / "examples" / "field" / "draft_synthetic.csv"


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_net_draft_of_constant_channels_at_known_angles():
    # 100 N at 0 deg, 200 N at 60 deg, 300 N at 90 deg -> 100 + 100 + 0
    forces = np.tile([100.0, 200.0, 300.0], (5, 1))
    assert compute_net_draft(forces, [0.0, 60.0, 90.0]) == pytest.approx(np.full(5, 200.0))


def test_net_draft_rejects_wrong_angle_count_and_range():
    with pytest.raises(InputError, match="angles_deg"):
        compute_net_draft([[1.0, 2.0, 3.0]], [0.0, 10.0])
    with pytest.raises(InputError, match="angles_deg"):
        compute_net_draft([[1.0, 2.0, 3.0]], [0.0, 10.0, 200.0])


def _ramp_plateau(n=1001, level=1000.0):
    t = np.linspace(0.0, 10.0, n)
    return t, np.clip(np.minimum(t, 10.0 - t) / 2.0, 0.0, 1.0) * level


def test_automatic_window_of_noise_free_ramps_is_the_plateau():
    t, f = _ramp_plateau()
    start, end = find_steady_window(t, f)
    assert (start, end) == pytest.approx((2.0, 8.0))


def test_automatic_window_trims_noisy_ramps():
    rng = np.random.default_rng(1)
    t, f = _ramp_plateau()
    noisy = f + rng.normal(0.0, 20.0, t.size)
    start, end = find_steady_window(t, noisy)
    assert 1.8 < start < 2.2
    assert 7.8 < end < 8.2
    mask = (t >= start) & (t <= end)
    assert noisy[mask].mean() == pytest.approx(1000.0, rel=0.01)


def test_automatic_window_rejects_bad_settings():
    t, f = _ramp_plateau(21)
    with pytest.raises(InputError, match="tolerance_sd"):
        find_steady_window(t, f, tolerance_sd=0.0)
    with pytest.raises(InputError, match="time"):
        find_steady_window(t[::-1], f)


def test_replicate_table_of_constant_passes():
    t = np.linspace(0.0, 4.0, 41)
    frames = []
    for rep, level in ((1, 900.0), (2, 950.0), (3, 1000.0)):
        # channel forces chosen so that sum F_i cos(theta_i) = level exactly
        frames.append(
            pd.DataFrame(
                {
                    "pass": rep,
                    "time": t,
                    "a": level / 2.0,
                    "b": level / 2.0 / math.cos(math.radians(60.0)) / 2.0,
                    "c": level / 4.0 / math.cos(math.radians(30.0)),
                }
            )
        )
    result = analyze_draft(pd.concat(frames), [0.0, 60.0, 30.0], window=(1.0, 3.0))
    assert result.passes["replicate"].tolist() == [1, 2, 3]
    assert result.passes["draft_mean"].tolist() == pytest.approx([900.0, 950.0, 1000.0])
    assert result.passes["draft_sd"].tolist() == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    assert result.passes["n_samples"].tolist() == [21, 21, 21]
    assert result.summary.n == 3
    assert result.summary.mean == pytest.approx(950.0)
    assert result.summary.sd == pytest.approx(50.0)
    assert result.summary.cv_percent == pytest.approx(100.0 * 50.0 / 950.0)
    assert result.window_rule == "explicit"
    assert result.series["steady"].sum() == 63


def test_single_pass_steady_mean_and_sd():
    t = np.linspace(0.0, 1.0, 5)
    df = pd.DataFrame({"time": t, "a": [10.0, 20.0, 30.0, 40.0, 50.0], "b": 0.0, "c": 0.0})
    result = analyze_draft(df, [0.0, 0.0, 0.0], window=(0.25, 0.75))
    row = result.passes.iloc[0]
    assert row["draft_mean"] == pytest.approx(30.0)
    assert row["draft_sd"] == pytest.approx(10.0)
    assert row["draft_cv_percent"] == pytest.approx(100.0 / 3.0)
    assert math.isnan(result.summary.sd)


def test_bad_tables_are_rejected():
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(InputError, match="time"):
        analyze_draft(pd.DataFrame({"a": t}), [0.0])
    with pytest.raises(InputError, match="channels"):
        analyze_draft(pd.DataFrame({"time": t, "a": ["x"] * 5}), [0.0])
    with pytest.raises(InputError, match="window"):
        analyze_draft(pd.DataFrame({"time": t, "a": t}), [0.0], window=(0.5, 0.5))
    with pytest.raises(InputError, match="missing"):
        analyze_draft(pd.DataFrame({"time": t, "a": t, "pass": [1, 1, None, 2, 2]}), [0.0])
    with pytest.raises(InputError, match="window"):
        analyze_draft(pd.DataFrame({"time": t, "a": t}), [0.0], window=(2.0, 3.0))


def test_angles_from_header_or_option(tmp_path):
    text = "# angles_deg = 0, 60, 90\ntime,a,b,c\n0,100,200,300\n1,100,200,300\n2,100,200,300\n"
    path = _write(tmp_path / "d.csv", text)
    assert analyze_draft_file(path, window=(0, 2)).summary.mean == pytest.approx(200.0)
    assert analyze_draft_file(path, [0, 0, 0], window=(0, 2)).summary.mean == pytest.approx(600.0)
    bare = _write(tmp_path / "bare.csv", "time,a,b,c\n0,1,1,1\n1,1,1,1\n")
    with pytest.raises(InputError, match="angles_deg"):
        analyze_draft_file(bare)


def test_example_file_is_labelled_and_gives_five_passes():
    assert "SYNTHETIC EXAMPLE" in EXAMPLE.read_text().splitlines()[0]
    result = analyze_draft_file(EXAMPLE)
    assert len(result.passes) == 5
    assert result.window_rule == "automatic"
    assert (result.passes["start"] > 1.0).all() and (result.passes["end"] < 14.0).all()
    assert 880.0 < result.summary.mean < 970.0


def test_cli_draft_json(tmp_path, capsys):
    text = "time,a,b,c\n0,100,200,300\n1,100,200,300\n2,100,200,300\n"
    path = _write(tmp_path / "d.csv", text)
    series = tmp_path / "series.csv"
    with pytest.raises(SystemExit) as exit_info:
        main(
            [
                "field",
                "draft",
                str(path),
                "--angles",
                "0,60,90",
                "--start",
                "0",
                "--end",
                "2",
                "--json",
                "--series-out",
                str(series),
            ]
        )
    assert exit_info.value.code in (0, None)
    payload = json.loads(capsys.readouterr().out)
    assert payload["summary"]["mean"] == pytest.approx(200.0)
    assert payload["window_rule"] == "explicit"
    assert payload["summary"]["sd"] is None  # one pass: no spread over passes, NaN -> null
    assert pd.read_csv(series)["draft_force"].tolist() == pytest.approx([200.0] * 3)


def test_cli_draft_text_on_example(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["field", "draft", str(EXAMPLE)])
    assert exit_info.value.code in (0, None)
    out = capsys.readouterr().out
    assert "draft force over passes (N)" in out and "CV" in out


@pytest.mark.parametrize(
    "args",
    [["--angles", "0,x,1"], ["--start", "1"], ["--angles", "0,0"]],
)
def test_cli_draft_bad_input_exits_2(tmp_path, capsys, args):
    path = _write(tmp_path / "d.csv", "time,a,b,c\n0,1,1,1\n1,1,1,1\n2,1,1,1\n3,1,1,1\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["field", "draft", str(path), *args])
    assert exit_info.value.code == 2
    assert "is not allowed" in capsys.readouterr().err


def test_cli_draft_missing_file_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["field", "draft", str(tmp_path / "none.csv"), "--angles", "0"])
    assert exit_info.value.code == 2
    assert "file" in capsys.readouterr().err
