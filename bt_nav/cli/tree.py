"""`bt-nav validate`, `bt-nav tree show|dump|export|import` and `bt-nav schema`: mission and hardware files.

Problems print one per line on stderr, compiler-style (`file:line:column: message`), and exit 2.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, TypeVar

import typer

from bt_nav.cli.errors import report_error
from bt_nav.errors import BtNavError

if TYPE_CHECKING:
    from bt_nav.missions import NodeSpec

EXIT_INVALID = 2
"""Exit status when a file is invalid (as for every bt_nav error)."""
T = TypeVar("T")

tree_app = typer.Typer(
    name="tree", help="Show, dump, export or import a mission's behaviour tree.", no_args_is_help=True
)

FileArgument = Annotated[Path, typer.Argument(help="A mission or subtree file (YAML).", show_default=False)]
RootOption = Annotated[
    Path | None, typer.Option("--root", help="Folder includes may not leave (default: the file's folder).")
]
OutputOption = Annotated[
    Path | None, typer.Option("--output", "-o", help="Write to this file (default: standard output).")
]


class ShowFormat(StrEnum):
    """What `tree show` draws: py_trees' text drawing, Graphviz DOT, SVG (needs Graphviz) or Mermaid."""

    TEXT = "text"
    DOT = "dot"
    MERMAID = "mermaid"
    SVG = "svg"


class SchemaKind(StrEnum):
    """Which file format `schema` describes."""

    MISSION = "mission"
    HARDWARE = "hardware"


class ExportFormat(StrEnum):
    """What `tree export` writes: BehaviorTree.CPP v4 XML, which Groot2 opens."""

    GROOT2 = "groot2"


def register(app: typer.Typer) -> None:
    """Add `validate`, `schema` and the `tree` group to the `bt-nav` app."""
    app.command("validate")(validate)
    app.command("schema")(schema)
    app.add_typer(tree_app)


def _load_or_exit(path: Path, root: Path | None) -> NodeSpec:
    from bt_nav.missions import load_tree  # the behaviour registry loads only for commands that read files

    return _or_exit(lambda: load_tree(path, root))


def _or_exit(work: Callable[[], T]) -> T:
    """Run `work`; on a bt_nav error print its problems and exit 2."""
    try:
        return work()
    except BtNavError as error:
        report_error(error)
        raise typer.Exit(code=EXIT_INVALID) from None


def _write(text: str, output: Path | None) -> None:
    text = text if text.endswith("\n") else text + "\n"
    if output is None:
        typer.echo(text, nl=False)
        return
    try:
        output.write_text(text, encoding="utf-8")
    except OSError as error:
        report_error(BtNavError(f"cannot write {output}: {error.strerror or error}"))
        raise typer.Exit(code=EXIT_INVALID) from None


def validate(
    files: Annotated[
        list[Path], typer.Argument(help="Mission, subtree or hardware files.", show_default=False)
    ],
    root: RootOption = None,
) -> None:
    """Check mission and hardware files (and .pt checkpoints); each problem as `file:line:col: message`."""
    from bt_nav.drivers.hardware_file import is_hardware_file, load_hardware
    from bt_nav.missions import load_tree
    from bt_nav.policies.checkpoint import validate_checkpoint

    invalid = False
    for path in files:
        try:
            if path.suffix == ".pt":
                validate_checkpoint(path)
            elif is_hardware_file(path):
                load_hardware(path)
            else:
                load_tree(path, root)
        except BtNavError as error:
            report_error(error)
            invalid = True
        else:
            typer.echo(f"{path}: ok")
    if invalid:
        raise typer.Exit(code=EXIT_INVALID)


@tree_app.command("show")
def show(
    file: FileArgument,
    output_format: Annotated[ShowFormat, typer.Option("--format", help="Drawing format.")] = ShowFormat.TEXT,
    detail: Annotated[bool, typer.Option("--detail", help="Show every node's parameters.")] = False,
    ascii_only: Annotated[
        bool, typer.Option("--ascii", help="Text: ASCII marks for memory and synchronise (M, s).")
    ] = False,
    root: RootOption = None,
    output: OutputOption = None,
) -> None:
    """Draw the tree a mission file builds, without running it."""
    from bt_nav.missions import graph_export
    from bt_nav.missions.loader import load_tree_and_context

    spec, context = _or_exit(lambda: load_tree_and_context(file, root))
    if output_format is ShowFormat.TEXT:
        text = graph_export.text_tree(spec, ascii_only=ascii_only, detail=detail, context=context)
    elif output_format is ShowFormat.DOT:
        text = graph_export.dot_text(spec, detail=detail, context=context)
    elif output_format is ShowFormat.MERMAID:
        text = graph_export.mermaid_text(spec, detail=detail, context=context)
    else:
        text = _or_exit(lambda: graph_export.svg_text(spec, detail=detail, context=context))
    _write(text, output)


@tree_app.command("dump")
def dump(file: FileArgument, root: RootOption = None) -> None:
    """Print the validated tree as a subtree file (includes inlined, every node named)."""
    from bt_nav.missions import dump_tree

    typer.echo(dump_tree(_load_or_exit(file, root)), nl=False)


@tree_app.command("export")
def export(
    file: FileArgument,
    output_format: Annotated[
        ExportFormat, typer.Option("--format", help="Interchange format.")
    ] = ExportFormat.GROOT2,
    root: RootOption = None,
    output: OutputOption = None,
) -> None:
    """Write the tree as BehaviorTree.CPP v4 XML, every node type in its TreeNodesModel (opens in Groot2)."""
    from bt_nav.missions import groot

    spec = _load_or_exit(file, root)
    _write(_or_exit(lambda: groot.export_groot2(spec, file.stem)), output)


@tree_app.command("import")
def import_(
    file: Annotated[
        Path, typer.Argument(help="A BehaviorTree.CPP v4 / Groot2 XML file.", show_default=False)
    ],
    output: OutputOption = None,
) -> None:
    """Read a BehaviorTree.CPP v4 XML tree back as a subtree file (YAML), checked as `validate` does."""
    from bt_nav.missions import dump_tree, groot

    spec = _or_exit(lambda: groot.import_groot2(file))
    _write(dump_tree(spec), output)


def schema(
    kind: Annotated[
        SchemaKind, typer.Argument(help="Which files: mission or hardware.")
    ] = SchemaKind.MISSION,
) -> None:
    """Print the JSON Schema of mission (or hardware) files, for yaml-language-server and other editors."""
    if kind is SchemaKind.HARDWARE:
        from bt_nav.drivers.hardware_file import hardware_json_schema

        typer.echo(json.dumps(hardware_json_schema(), indent=2))
        return
    from bt_nav.missions import default_registry, mission_json_schema

    typer.echo(json.dumps(mission_json_schema(default_registry()), indent=2))
