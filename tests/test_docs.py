"""Runs the Python examples of the docs, so they cannot rot."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import typer
from typer.core import TyperGroup

from bt_nav.errors import TreeLoadError
from bt_nav.missions import builtin_registry, load_tree, mission_json_schema
from bt_nav.missions.groot import tree_nodes_model

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"


def _python_blocks(path: Path) -> list[str]:
    """Each block, preceded by blank lines so tracebacks give the doc's own line numbers."""
    text = path.read_text()
    return [
        "\n" * text.count("\n", 0, match.start(1)) + match.group(1)
        for match in re.finditer(r"```python\n(.*?)```", text, flags=re.DOTALL)
    ]


def _examples(path: Path) -> list[tuple[str, str]]:
    """Each python block (as `_python_blocks` gives it) with the `text` block right under it, or ""."""
    text = path.read_text()
    fences = list(re.finditer(r"```(\w*)\n(.*?)```", text, flags=re.DOTALL))
    examples = []
    for fence, after in zip(fences, [*fences[1:], None], strict=True):
        if fence.group(1) != "python":
            continue
        shown = ""
        if after is not None and after.group(1) == "text" and not text[fence.end() : after.start()].strip():
            shown = after.group(2)
        examples.append(("\n" * text.count("\n", 0, fence.start(2)) + fence.group(2), shown))
    return examples


@pytest.mark.parametrize("doc", ["testing.md", "api.md"])
def test_doc_examples_run_and_print_what_the_page_shows(
    doc: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each page's blocks run in order in one namespace (a walkthrough builds on its earlier steps).

    A block prints exactly the `text` block under it (nothing, without one), so a figure the page
    quotes (a time, a count, a list of files) is checked like its assertions.
    """
    monkeypatch.chdir(ROOT)  # the examples name files as seen from the repository root
    examples = _examples(DOCS / doc)
    assert examples
    namespace = {"__name__": "docs_example"}
    for code, shown in examples:
        exec(compile(code, str(DOCS / doc), "exec"), namespace)
        first_line = code.count("\n", 0, len(code) - len(code.lstrip("\n"))) + 1
        assert capsys.readouterr().out == shown, f"{doc}:{first_line}: the block prints other than shown"


def _apply(diff: str, code: str) -> str:
    """`code` with each hunk of a unified `diff` applied; a hunk whose old lines are not in `code` fails."""
    for hunk in re.split(r"^@@.*@@\n", diff, flags=re.MULTILINE)[1:]:
        lines = hunk.splitlines(keepends=True)
        old = "".join(line[1:] for line in lines if line[0] in " -")
        new = "".join(line[1:] for line in lines if line[0] in " +")
        assert code.count(old) == 1, f"hunk does not apply:\n{old}"
        code = code.replace(old, new)
    return code


def test_adding_a_parameter_is_the_diff_of_one_file(tmp_path: Path) -> None:
    """The diff in testing.md, applied to the behaviour's module alone, gives mission files the parameter."""
    text = (DOCS / "testing.md").read_text()
    (diff,) = re.findall(r"```diff\n(.*?)```", text, flags=re.DOTALL)
    assert len(set(re.findall(r"^(?:---|\+\+\+) [ab]/(\S+)", diff, flags=re.MULTILINE))) == 1  # one file
    blocks = _python_blocks(DOCS / "testing.md")
    module, plugin = blocks[0], next(block for block in blocks if "\ndef register(" in block)
    namespace = {"__name__": "docs_example"}
    code = _apply(diff, module.split("\nharness = ")[0]) + plugin
    exec(compile(code, "gps_accurate", "exec", dont_inherit=True), namespace)  # annotations evaluated
    registry = builtin_registry()
    namespace["register"](registry)  # type: ignore[operator]
    tree = "tree:\n  type: gps_accurate\n  max_fix_age_s: {}\n"
    (tmp_path / "ok.yaml").write_text(tree.format(1.5))
    assert load_tree(tmp_path / "ok.yaml", registry=registry).build().config.max_fix_age_s == 1.5
    (tmp_path / "bad.yaml").write_text(tree.format(0))
    with pytest.raises(
        TreeLoadError, match=r"bad.yaml:3:18: 'max_fix_age_s': Input should be greater than 0"
    ):
        load_tree(tmp_path / "bad.yaml", registry=registry)
    assert "max_fix_age_s" in json.dumps(mission_json_schema(registry)["$defs"]["GpsAccurateNode"])
    (node,) = [entry for entry in tree_nodes_model(registry) if entry.get("ID") == "gps_accurate"]
    assert [(port.tag, port.get("name")) for port in node] == [
        ("input_port", "max_accuracy_m"), ("input_port", "max_fix_age_s"),  # its parameters
        ("output_port", "log_events"), ("input_port", "sensors_gps"),  # its data flow
    ]  # fmt: skip


README = (ROOT / "README.md").read_text()


def _section(text: str, heading: str) -> str:
    """The body of the `## {heading}` section of a page."""
    return text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]


def _command_paths(group: TyperGroup, prefix: str = "") -> list[str]:
    """Every runnable command of a command group, as typed after `bt-nav` (`tree show`, `train online`)."""
    paths = []
    for name, command in group.commands.items():
        if isinstance(command, TyperGroup):
            paths += _command_paths(command, f"{prefix}{name} ")
        else:
            paths.append(prefix + name)
    return paths


def test_the_readme_commands_table_names_every_command() -> None:
    from bt_nav.cli.main import app

    rows = [line for line in _section(README, "Commands").splitlines() if line.startswith("| `bt-nav ")]
    table = "\n".join(rows)
    root = typer.main.get_command(app)
    assert isinstance(root, TyperGroup)
    assert [path for path in _command_paths(root) if f"`bt-nav {path}" not in table] == []


def test_the_readme_live_view_command_runs_at_a_speed_a_person_can_follow() -> None:
    from bt_nav.settings import parse_speed

    command = re.findall(r"`(bt-nav run [^`]*)`", _section(README, "What it looks like"))[0]
    speed = re.search(r"--speed (\S+)", command)
    assert speed is not None, f"{command!r} runs at the default speed, max: over in a few seconds"
    speedup = parse_speed(speed.group(1))
    assert speedup is not None and 1.0 <= speedup <= 20.0, command


def test_testing_md_shows_the_import_of_every_testing_helper_it_uses() -> None:
    import bt_nav.testing

    text = (DOCS / "testing.md").read_text()
    imported = set(re.findall(r"from bt_nav\.testing import ([\w, ]+)", text))
    names = {name.strip() for line in imported for name in line.split(",")}
    bare = r"`[^`]*(?<!bt_nav\.testing\.)\b{}\b[^`]*`"  # a qualified name shows where it comes from
    used = {name for name in bt_nav.testing.__all__ if re.search(bare.format(name), text)}
    assert used - names == set(), "show `from bt_nav.testing import ...` for these in a python block"
