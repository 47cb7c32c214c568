"""Every command's --help: readable at 80 columns, with an example, markup-free."""

from __future__ import annotations

import re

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


def _source_texts(cmd) -> list[str]:
    """The help texts a command is written with: its docstring and each parameter's help."""
    return [cmd.help or "", *(getattr(p, "help", None) or "" for p in cmd.params)]


@pytest.mark.parametrize("argv", _commands(), ids=" ".join)
def test_help_is_plain_text_that_loses_nothing_in_brackets(argv):
    """At 80 columns: no RST ``literal`` markup, every [bracketed] text of the source (units
    such as [s], [search]) shown, no doubled brackets in the usage line, no word split at
    a hyphen across two lines."""
    out = CliRunner().invoke(app, [*argv, "--help"], terminal_width=80).output
    flat = " ".join(out.split())
    assert "``" not in out, "RST double backticks in the help"
    for text in _source_texts(_command(argv)):
        for bracketed in re.findall(r"\[[^\[\]\n]+\]", text):
            assert " ".join(bracketed.split()) in flat, f"{bracketed} is lost from the help"
    usage = out.splitlines()[0]
    assert "[[" not in usage and "]]" not in usage, usage
    broken = [line for line in out.splitlines() if re.search(r"[A-Za-z0-9]-$", line)]
    assert not broken, f"a word split at a hyphen: {broken}"


@pytest.mark.parametrize("group", [[], ["scenario"]], ids=["locoman", "locoman scenario"])
def test_command_lists_show_each_summary_whole(group):
    """At 80 columns the command list of ``locoman --help`` (and of a sub-app) shows every
    command's one-line summary whole: no cut ("..."), no sentence ended inside brackets."""
    out = CliRunner().invoke(app, [*group, "--help"], terminal_width=80)
    assert out.exit_code == 0, out.output
    listing = out.output.split("Commands:", 1)[1].splitlines()
    rows = [line.split(None, 1) for line in listing if line.strip()]
    assert len(rows) == len(_command(group).commands)
    for name, summary in rows:
        assert not summary.endswith("..."), f"{name}: the summary is cut: {summary!r}"
        assert summary.count("(") == summary.count(")"), f"{name}: {summary!r}"
