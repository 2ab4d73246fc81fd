import json
from importlib.resources import files

import pandas as pd
import pytest
from typer.testing import CliRunner

from soilbin.cli import app, main

TABLE1 = str(files("soilbin") / "data" / "table1_ccd_bulk_density.csv")
FACTORS = "yield_strength_Pa,cohesion_energy_density_J_m3,restitution"


def _run(args):
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return result.stdout


def _exit_code(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr().err


def test_shear_fit_json_and_figure(tmp_path):
    data = tmp_path / "shear.csv"
    data.write_text("normal_stress_Pa,shear_stress_Pa\n15000,20000\n25000,30000\n35000,40000\n")
    out = json.loads(
        _run(["shear", "fit", str(data), "--json", "--figure", str(tmp_path / "e.png")])
    )
    assert out["intercept_Pa"] == pytest.approx(5000.0)
    assert out["friction_angle_deg"] == pytest.approx(45.0)
    assert (tmp_path / "e.png").exists()
    assert "J/m³" in _run(["shear", "fit", str(data)])


def test_shear_fit_missing_column_names_it(tmp_path, capsys):
    data = tmp_path / "bad.csv"
    data.write_text("normal_stress_Pa,load\n1,2\n2,3\n3,4\n")
    code, err = _exit_code(["shear", "fit", str(data)], capsys)
    assert code == 2 and "shear-stress column" in err


def test_friction_incline_json():
    out = json.loads(_run(["friction", "incline", "45", "45", "--json"]))
    assert out["mean"] == pytest.approx(1.0) and out["std"] == pytest.approx(0.0)


def test_doe_ccd_writes_design(tmp_path):
    path = tmp_path / "design.csv"
    _run(
        [
            "doe",
            "ccd",
            "--factor",
            "a:0:1",
            "--factor",
            "b:10:20",
            "--factor",
            "c:-1:1",
            "--center",
            "4",
            "--seed",
            "2",
            "--out",
            str(path),
        ]
    )
    design = pd.read_csv(path)
    assert len(design) == 8 + 6 + 4
    assert {"a", "a_coded", "run_order", "std_order"} <= set(design.columns)
    assert design["std_order"].tolist() != list(range(1, 19))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--factor", "a:1:1", "--factor", "b:0:1"], "LOW < HIGH"),
        (["--factor", "a:0:1", "--factor", "b:0:1", "--face", "ccc"], "ccf"),
        (["--factor", "a:0:1", "--factor", "a:0:2"], "once"),
    ],
)
def test_doe_ccd_bad_input(tmp_path, capsys, args, message):
    code, err = _exit_code(["doe", "ccd", *args, "--out", str(tmp_path / "d.csv")], capsys)
    assert code == 2 and message in err


def test_rsm_fit_json_schema():
    out = json.loads(
        _run(
            [
                "rsm",
                "fit",
                TABLE1,
                "--response",
                "bulk_density_kg_m3",
                "--factors",
                FACTORS,
                "--json",
            ]
        )
    )
    rows = {row["term"]: row for row in out["anova"]}
    assert next(iter(rows)) == "model" and list(rows)[-4:] == [
        "residual",
        "lack_of_fit",
        "pure_error",
        "total",
    ]
    assert all(set(row) == {"term", "sum_sq", "df", "mean_sq", "F", "p"} for row in rows.values())
    assert rows["yield_strength_Pa:restitution"]["F"] == pytest.approx(71.88, abs=0.005)
    assert rows["restitution^2"]["p"] == pytest.approx(0.3095, abs=5e-5)
    assert rows["pure_error"]["F"] is None
    assert {"Intercept", "yield_strength_Pa^2"} <= set(out["coefficients_coded"])
    assert set(out["coefficients_actual"]) == set(out["coefficients_coded"])
    assert out["r2"] > out["adj_r2"] > out["pred_r2"] > 0.99


def test_rsm_fit_reduce_text_and_contours(tmp_path):
    text = _run(
        [
            "rsm",
            "fit",
            TABLE1,
            "--response",
            "bulk_density_kg_m3",
            "--factors",
            FACTORS,
            "--reduce",
            "0.05",
            "--contours",
            str(tmp_path / "c.png"),
        ]
    )
    assert "lack_of_fit" in text and "removed (p > 0.05)" in text and "adeq precision" in text
    assert (tmp_path / "c.png").exists()


def test_rsm_optimize_hits_target():
    out = json.loads(
        _run(
            [
                "rsm",
                "optimize",
                TABLE1,
                "--response",
                "bulk_density_kg_m3",
                "--factors",
                FACTORS,
                "--target",
                "1516",
                "--reduce",
                "0.05",
                "--json",
            ]
        )
    )
    assert out["predicted"] == pytest.approx(1516.0, abs=1e-6) and out["target_met"]
    assert 30000 <= out["factors"]["yield_strength_Pa"] <= 60000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--response", "density", "--factors", FACTORS], "response = 'density'"),
        (["--response", "bulk_density_kg_m3", "--factors", "yield_strength_Pa,x"], "x"),
    ],
)
def test_rsm_fit_unknown_column(capsys, args, message):
    code, err = _exit_code(["rsm", "fit", TABLE1, *args], capsys)
    assert code == 2 and message in err and "must be a column" in err


def test_rsm_fit_too_few_runs(tmp_path, capsys):
    small = tmp_path / "small.csv"
    pd.read_csv(TABLE1).head(9).to_csv(small, index=False)
    code, err = _exit_code(
        ["rsm", "fit", str(small), "--response", "bulk_density_kg_m3", "--factors", FACTORS], capsys
    )
    assert code == 2 and "runs = 9" in err
