from typer.testing import CliRunner

from soilbin.cli import app


def test_version_command_prints_package_version():
    from soilbin import __version__

    result = CliRunner().invoke(app, ["version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == __version__
