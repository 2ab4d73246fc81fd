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


def test_every_command_that_reads_an_input_file_takes_set_and_the_long_ones_quiet():
    def options(*command):
        result = CliRunner().invoke(app, [*command, "--help"], terminal_width=200)
        assert result.exit_code == 0, result.output
        return result.output

    takes_a_file = ["run", "bed prepare", "analyse", "repose", "packing", "calibrate", "study run"]
    for command in takes_a_file:
        assert "--set" in options(*command.split()), command
    for command in ["run", "bed prepare", "repose", "packing", "demo", "study run"]:
        assert "--quiet" in options(*command.split()), command
    assert "--quiet" not in options("version")
