"""Every command's --help: readable at 80 columns, with an example, markup-free."""

from __future__ import annotations

import pytest
import typer
from typer.testing import CliRunner

from locoman.coordinator.cli import app

GROUP = typer.main.get_command(app)


def _commands() -> list[list[str]]:
    out = []
    for name, cmd in GROUP.commands.items():
        if hasattr(cmd, "commands"):  # a sub-app (typer vendors click)
            out += [[name, sub] for sub in cmd.commands]
        else:
            out.append([name])
    return out


def _command(argv: list[str]):
    cmd = GROUP
    for name in argv:
        cmd = cmd.commands[name]
    return cmd


@pytest.mark.parametrize("argv", _commands(), ids=" ".join)
def test_help_fits_80_columns_and_shows_an_example(argv):
    """At 80 columns no help line is longer, no option name is cut, and the help shows an
    example of the command."""
    out = CliRunner().invoke(app, [*argv, "--help"], terminal_width=80)
    assert out.exit_code == 0, out.output
    assert max(len(line) for line in out.output.splitlines()) <= 80
    for param in _command(argv).params:
        for name in (*param.opts, *param.secondary_opts):
            if name.startswith("-"):
                assert name in out.output, f"{name} is cut from the help"
    assert "Example:" in out.output


def test_run_help_keeps_the_search_table_name_and_the_presets():
    """`run --help` names the [search] table (no markup swallows it) and the rule presets."""
    out = CliRunner().invoke(app, ["run", "--help"], terminal_width=80)
    assert "[search] rules: discovery | paper" in " ".join(out.output.split())
    assert "--goal-only-at-limit / --all-at-limit" in out.output
