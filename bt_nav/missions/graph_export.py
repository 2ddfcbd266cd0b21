"""Draw a mission tree as text, Graphviz DOT, SVG or Mermaid, optionally with every node's parameters.

Text and DOT come from py_trees' own drawings (`py_trees.display.unicode_tree`, `dot_tree`) of the
built tree, so they show what runs; `detail` adds each node's effective parameters (defaults filled
in, and the mission-wide values a node is built with, such as PatienceTimeout's patience model). SVG
is the DOT graph laid out by Graphviz's `dot` program, which must be installed; Mermaid (for Markdown
viewers such as GitHub's) is written from the validated tree.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable

import py_trees
import pydot

from bt_nav.errors import ConfigError
from bt_nav.missions.registry import BuildContext, NodeKind
from bt_nav.missions.schema import NodeSpec

GRAPHVIZ_HINT = (
    "SVG needs Graphviz's `dot` program, which is not installed: "
    "apt install graphviz (Debian/Ubuntu), brew install graphviz (macOS) or conda install graphviz"
)
_MERMAID_SHAPES: dict[NodeKind, tuple[str, str]] = {
    NodeKind.COMPOSITE: ("[", "]"),
    NodeKind.DECORATOR: ("[/", "/]"),
    NodeKind.LEAF: ("([", "])"),
}
"""Mermaid node shapes: composites are boxes, decorators parallelograms, leaves stadiums."""
_MERMAID_ESCAPES = {"&": "#amp;", '"': "#quot;", "<": "#lt;", ">": "#gt;"}


def parameter_lines(spec: NodeSpec, context: BuildContext | None = None) -> list[str]:
    """`key=value` for each of the node's parameters, defaults included (`value_text`).

    The mission-wide values the node is built with (`NodeType.shared_params`, from `context`, default
    values without one) follow its own, so PatienceTimeout shows the patience it will have.
    """
    values = spec.params.model_dump(mode="json")
    shared = spec.node_type.shared_params
    if shared is not None:
        values |= shared(context or BuildContext()).model_dump(mode="json")
    return [f"{key}={value_text(value)}" for key, value in values.items()]


def value_text(value: object) -> str:
    """A parameter value as drawings show it: text that is no JSON as itself, anything else as JSON."""
    if isinstance(value, str):
        try:
            json.loads(value)
        except ValueError:
            return value
    return json.dumps(value, ensure_ascii=False)


def _details(spec: NodeSpec, context: BuildContext | None) -> dict[str, list[str]]:
    """Parameter lines by node name (names are unique across a validated tree)."""
    return {node.name: parameter_lines(node, context) for _, node in spec.walk()}


def text_tree(
    spec: NodeSpec, *, ascii_only: bool = False, detail: bool = False, context: BuildContext | None = None
) -> str:
    """py_trees' drawing of the tree built with `context`; with `detail`, each node's parameters after it."""
    draw: Callable[..., str] = py_trees.display.ascii_tree if ascii_only else py_trees.display.unicode_tree
    lines = draw(spec.build(context or BuildContext()), show_status=False).splitlines()
    if not detail:
        return "\n".join(lines)
    nodes = [node for _, node in spec.walk()]
    assert len(lines) == len(nodes), "py_trees draws one line per node, parents first"
    details = _details(spec, context)
    return "\n".join(
        f"{line}  ({', '.join(details[node.name])})" if details[node.name] else line
        for line, node in zip(lines, nodes, strict=True)
    )


def dot_graph(spec: NodeSpec, *, detail: bool = False, context: BuildContext | None = None) -> pydot.Dot:
    """py_trees' DOT graph of the tree built with `context`, named after its root; `detail`: parameters."""
    graph = py_trees.display.dot_tree(spec.build(context or BuildContext()))
    graph.set_name(spec.name)
    if detail:
        details = _details(spec, context)
        for node in graph.get_nodes():
            lines = details.get(node.get_name().strip('"'), [])
            if lines:
                label = str(node.get("label")).strip('"')
                node.set("label", "\n".join([label, *lines]))
    return graph


def dot_text(spec: NodeSpec, *, detail: bool = False, context: BuildContext | None = None) -> str:
    """The tree in Graphviz's DOT language."""
    text: str = dot_graph(spec, detail=detail, context=context).to_string()
    return text


def svg_text(spec: NodeSpec, *, detail: bool = False, context: BuildContext | None = None) -> str:
    """The tree as an SVG image, laid out by Graphviz's `dot`.

    Raises:
        ConfigError: Graphviz's `dot` program is not on the PATH (the message says how to install it).
    """
    if shutil.which("dot") is None:
        raise ConfigError(GRAPHVIZ_HINT)
    graph = dot_graph(spec, detail=detail, context=context)
    svg: object = graph.create(prog="dot", format="svg")  # bytes, typed as str
    return svg.decode("utf-8") if isinstance(svg, bytes) else str(svg)


def mermaid_text(spec: NodeSpec, *, detail: bool = False, context: BuildContext | None = None) -> str:
    """The tree as a Mermaid flowchart, top-down, each node labelled with its name and type."""
    lines = ["flowchart TD"]
    ids: dict[int, str] = {}
    parents: list[NodeSpec] = []
    for depth, node in spec.walk():
        del parents[depth:]
        ids[id(node)] = node_id = f"n{len(ids)}"
        label = [_mermaid_escape(node.name), f"<i>{node.type}</i>"]
        if detail:
            label += [_mermaid_escape(line) for line in parameter_lines(node, context)]
        opening, closing = _MERMAID_SHAPES[node.node_type.kind]
        lines.append(f'    {node_id}{opening}"{"<br/>".join(label)}"{closing}')
        if parents:
            lines.append(f"    {ids[id(parents[-1])]} --> {node_id}")
        parents.append(node)
    return "\n".join(lines)


def _mermaid_escape(text: str) -> str:
    return "".join(_MERMAID_ESCAPES.get(character, character) for character in text)
