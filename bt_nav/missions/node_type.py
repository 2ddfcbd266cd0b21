"""What a registry entry is: a node type's parameter model, builder and kind, and what builders get.

`bt_nav.missions.registry` holds the entries by name; `bt_nav.missions.builtin_types` defines bt_nav's
own. A plugin writes its entries with `leaf_type` (or `NodeType` for a decorator or composite).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Generic, TypeVar

import py_trees
from pydantic import BaseModel, ConfigDict, Field

from bt_nav.behaviours.config import BehaviourConfig
from bt_nav.blackboard.command import PulseMap
from bt_nav.patience import PatienceModel

Behaviour = py_trees.behaviour.Behaviour
_BLACKBOARD_KEY = r"^(/[A-Za-z_][A-Za-z0-9_]*)+$"


class NodeKind(StrEnum):
    """How many children a node type takes: none, exactly one, or one or more."""

    LEAF = "leaf"
    DECORATOR = "decorator"
    COMPOSITE = "composite"


Params = BehaviourConfig
"""Base of every node type's parameter model: strict, frozen, no unknown keys (a behaviour's config)."""


class BlackboardRef(BaseModel):
    """A blackboard key given as a parameter value, written `{bb: /mission/state}` in a file.

    Args:
        bb: The absolute, namespaced key.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)
    bb: str = Field(pattern=_BLACKBOARD_KEY, description="Absolute blackboard key, e.g. /mission/state.")


@dataclass(frozen=True)
class BuildContext:
    """Mission-wide values the builders hand to behaviours.

    Args:
        patience: The patience model of `patience_timeout` nodes.
        pulses: The robot's RC pulse map for nodes that command the motors.
    """

    patience: PatienceModel = field(default_factory=PatienceModel)
    pulses: PulseMap = field(default_factory=PulseMap)


P = TypeVar("P", bound=BaseModel)
Builder = Callable[[P, str, Sequence[Behaviour], BuildContext], Behaviour]
"""Make a fresh behaviour from validated parameters, its name, its built children and the context."""
ChildCheck = Callable[[P, Sequence[str]], str | None]
"""Check parameters against the children's names; return a problem message or None."""


@dataclass(frozen=True)
class NodeType(Generic[P]):
    """One entry of the registry.

    Args:
        name: The `type:` written in files (lower snake case).
        params: The pydantic model of the node's parameters.
        build: The builder.
        kind: Leaf, decorator or composite.
        default_name: The node name used when a file gives none.
        summary: One line for the JSON Schema and docs.
        check_children: Optional check of parameters that refer to children (by name).
        shared_params: The mission-wide values the builder takes from the context, as a model (the
            patience model of `patience_timeout`), so a drawing can show them beside the parameters.
    """

    name: str
    params: type[P]
    build: Builder[P]
    kind: NodeKind
    default_name: str
    summary: str
    check_children: ChildCheck[P] | None = None
    shared_params: Callable[[BuildContext], BaseModel] | None = None


def leaf_type(
    name: str,
    config: type[P],
    make: Callable[[str, P, BuildContext], Behaviour],
    default_name: str,
    summary: str,
) -> NodeType[P]:
    """The registry entry of a leaf behaviour: its parameters are its config model, whole.

    Args:
        name: The `type:` written in files.
        config: The behaviour's config model (its fields are the node's parameters).
        make: A fresh behaviour from its node name, validated config and the mission's context.
        default_name: The node name used when a file gives none.
        summary: One line for the JSON Schema and docs.
    """

    def build(p: P, node_name: str, _: Sequence[Behaviour], ctx: BuildContext) -> Behaviour:
        return make(node_name, p, ctx)

    return NodeType(name, config, build, NodeKind.LEAF, default_name, summary)
