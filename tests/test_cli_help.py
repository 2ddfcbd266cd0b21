"""Every command's help says what its parser takes, and its prose wraps to the terminal, not the source."""

from __future__ import annotations

import pytest
import typer
import typer.rich_utils
from typer.core import TyperGroup
from typer.testing import CliRunner

from bt_nav.cli.main import app


def _command_paths(group: TyperGroup, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """The group itself and everything under it, as the words typed after `bt-nav`."""
    paths = [prefix]
    for name, command in group.commands.items():
        if isinstance(command, TyperGroup):
            paths += _command_paths(command, (*prefix, name))
        else:
            paths.append((*prefix, name))
    return paths


ROOT_GROUP = typer.main.get_command(app)
assert isinstance(ROOT_GROUP, TyperGroup)
PATHS = _command_paths(ROOT_GROUP)


def _help(path: tuple[str, ...], width: int, monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setattr(typer.rich_utils, "MAX_WIDTH", width)
    result = CliRunner().invoke(app, [*path, "--help"])
    assert result.exit_code == 0, result.output
    return result.output


@pytest.mark.parametrize("path", PATHS, ids=lambda path: " ".join(path) or "bt-nav")
def test_flags_are_shown_without_a_value_type(path: tuple[str, ...], monkeypatch: pytest.MonkeyPatch) -> None:
    assert "<bool>" not in _help(path, 120, monkeypatch)  # `--detail <bool>` read as if `--detail yes` parsed


def test_a_flag_takes_no_value_as_its_help_shows() -> None:
    result = CliRunner().invoke(app, ["tree", "show", "trees/encinitas_low.yaml", "--detail", "yes"])
    assert result.exit_code == 2 and "unexpected extra argument" in result.output


def test_run_help_breaks_its_paragraphs_only_where_the_terminal_ends(monkeypatch: pytest.MonkeyPatch) -> None:
    wide = _help(("run",), 200, monkeypatch)
    assert "interrupted; the summary is written on every way out once the mission has started." in wide
    lines = _help(("run",), 60, monkeypatch).splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().startswith("Exits 0"))
    paragraph = lines[start : next(i for i in range(start, len(lines)) if not lines[i].strip())]
    assert len(paragraph) > 1 and all(len(line.strip()) > 45 for line in paragraph[:-1]), paragraph  # filled


def test_reflow_joins_prose_lines_and_keeps_indented_lists() -> None:
    from bt_nav.cli.help import reflow

    assert reflow("First line.\n\nA second\nparagraph.") == "First line.\n\nA second paragraph."
    listed = "Args:\n    port: the URL.\n    timeout_s: seconds."
    assert reflow(listed) == listed
    assert reflow(None) is None
