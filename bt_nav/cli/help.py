"""Help screens that match what the parser takes: flags without a value type, prose that wraps to fit.

Typer's rich help labels every flag `<bool>`, as if `--detail yes` were accepted, though a flag takes
no value. It also keeps the line breaks of a docstring's later paragraphs, so they break mid-sentence
on any terminal narrower or wider than the docstring. These classes fix both for every bt-nav command.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup, TyperOption


def reflow(text: str | None) -> str | None:
    """`text` with each prose paragraph on one line; a paragraph with indented lines (a list) keeps them."""
    if text is None:
        return None
    paragraphs = text.strip().split("\n\n")
    return "\n\n".join(
        paragraph
        if any(line[:1].isspace() for line in paragraph.splitlines()[1:])
        else " ".join(line.strip() for line in paragraph.splitlines())
        for paragraph in paragraphs
    )


def _untyped_flags(params: Iterable[object]) -> None:
    """Give each flag an empty metavar, which the help shows in place of `<bool>`."""
    for param in params:
        if isinstance(param, TyperOption) and param.is_flag and param.metavar is None:
            param.metavar = ""


class _TypeFreeHelp:
    """Mixed into a click command or group: its help shows flags without a type and reflows its docstring."""

    help: str | None
    params: list[Any]

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.help = reflow(self.help)
        _untyped_flags(self.params)

    def get_help_option(self, ctx: Any) -> Any:
        """The `--help` flag, without a type in the help."""
        option = super().get_help_option(ctx)  # type: ignore[misc]
        _untyped_flags([option])
        return option


class HelpCommand(_TypeFreeHelp, TyperCommand):
    """A command whose help shows flags without a type and reflows its docstring."""


class HelpGroup(_TypeFreeHelp, TyperGroup):
    """A command group whose help shows flags without a type and reflows its docstring."""


def use_help_classes(app: typer.Typer) -> None:
    """Make every command and group registered on `app` (and on its groups) draw help as above."""
    app.info.cls = HelpGroup
    for command in app.registered_commands:
        if command.cls in (None, TyperCommand):  # a command that chose its own class keeps it
            command.cls = HelpCommand
    for group in app.registered_groups:
        if group.typer_instance is not None:
            use_help_classes(group.typer_instance)
