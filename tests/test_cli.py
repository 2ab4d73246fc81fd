from typer.testing import CliRunner

from soilbin.cli import app


def test_version_command_prints_package_version():
    from soilbin import __version__

    result = CliRunner().invoke(app, ["version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == __version__


def test_engine_benchmark_refuses_a_repeat_below_one():
    from soilbin.errors import InputError

    result = CliRunner().invoke(app, ["bench", "engine", "--repeat", "0"])
    assert isinstance(result.exception, InputError)  # main() prints it as one line, status 2
    assert "repeat" in str(result.exception) and ">= 1" in str(result.exception)


def test_engine_benchmark_refuses_an_unknown_rolling_model():
    from soilbin.errors import InputError

    result = CliRunner().invoke(app, ["bench", "engine", "--rolling", "B"])
    assert isinstance(result.exception, InputError)
    assert "rolling_model" in str(result.exception)
