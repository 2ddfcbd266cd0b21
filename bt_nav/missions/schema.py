"""The mission file format as pydantic models, the validated tree (`NodeSpec`), and its JSON Schema.

A mission file holds `mission`, `world`, `route`, `patience`, `control`, `robot` and `tree`; a subtree
file (the target of `{type: subtree, file: ...}`) holds `tree` and an optional `description`. The
loader validates the sections with `MissionHeader` / `SubtreeHeader` and walks `tree` node by node; the
JSON Schema adds the tree as a union of the registry's node types, discriminated by `type`.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated, Any, ForwardRef, Literal, get_args

import py_trees
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    TypeAdapter,
    create_model,
    field_validator,
    model_validator,
)

from bt_nav.blackboard.command import PulseMap
from bt_nav.errors import SourceLocation
from bt_nav.missions.registry import SUBTREE, BuildContext, NodeKind, NodeType, Registry
from bt_nav.patience import (
    MAX_DECISION_INTERVAL_S,
    MIN_DECISION_INTERVAL_S,
    SEROTONIN_PRESETS,
    PatienceModel,
)
from bt_nav.settings import MAX_RATE_HZ, MAX_TIME_LIMIT_S

SCHEMA_ID = "https://bt-nav.invalid/mission.schema.json"


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class MissionInfo(_Section):
    """The `mission:` section: what the mission is called and what it is for."""

    name: str = Field(min_length=1, description="Short name, used in logs and reports.")
    description: str = Field("", description="What the mission does.")


class WaypointSpec(_Section):
    """One inline waypoint on WGS84."""

    lat_deg: float = Field(ge=-90.0, le=90.0, description="Latitude, degrees.")
    lon_deg: float = Field(ge=-180.0, le=180.0, description="Longitude, degrees.")
    name: str | None = Field(None, min_length=1, description="Label (WP1, WP2, ... by default).")


class RouteSpec(_Section):
    """The `route:` section: a named route of the world, or inline waypoints (exactly one of them)."""

    world_route: str | None = Field(None, min_length=1, description="A route of the mission's `world`.")
    waypoints: list[WaypointSpec] | None = Field(None, min_length=1, description="Waypoints, in order.")

    @model_validator(mode="after")
    def _exactly_one(self) -> RouteSpec:
        if (self.world_route is None) == (self.waypoints is None):
            raise ValueError("give either `world_route` or `waypoints`")
        return self


StartRule = Literal["route_start", "first_waypoint"]
"""Where the simulated robot starts: the world route's start pose (the default), or at the first waypoint."""


class StartPose(_Section):
    """The `start:` section as a pose: where the simulated robot starts and which way it faces."""

    lat_deg: float = Field(ge=-90.0, le=90.0, description="Latitude, degrees.")
    lon_deg: float = Field(ge=-180.0, le=180.0, description="Longitude, degrees.")
    heading_deg: float = Field(ge=0.0, lt=360.0, description="Heading, degrees clockwise from true north.")


def _start_member(value: object) -> str:
    """The union member a `start:` value is checked against: a rule name, or a pose."""
    return "rule" if isinstance(value, str) else StartPose.__name__


StartSpec = Annotated[
    Annotated[StartRule, Tag("rule")] | Annotated[StartPose, Tag(StartPose.__name__)],
    Discriminator(_start_member),
]
"""`route_start`, `first_waypoint`, or a `StartPose`."""
_START_CHOICES = (
    f"{', '.join(repr(rule) for rule in get_args(StartRule))} or a pose {{lat_deg, lon_deg, heading_deg}}"
)


SerotoninPreset = Literal["low", "high"]


class PatienceSpec(_Section):
    """The `patience:` section: a serotonin level (preset or number) and any model parameter."""

    serotonin: SerotoninPreset | Annotated[float, Field(ge=0.0, le=1.0)] | None = Field(
        None, description="5-HT level: 'low', 'high', or a number in [0, 1]."
    )
    """Checked by `_known_level` first, so a bad value gets one message rather than one per union member."""
    reward_prior: float | None = Field(None, gt=0.0, lt=1.0, description="Prior p, instead of serotonin.")
    mu_s: float | None = Field(None, description="Mean expected arrival time, s.")
    sigma_s: float | None = Field(None, gt=0.0, description="Spread of the expected arrival time, s.")
    beta: float | None = Field(None, ge=0.0, description="Softmax inverse temperature.")
    decision_interval_s: float | None = Field(
        None, ge=MIN_DECISION_INTERVAL_S, le=MAX_DECISION_INTERVAL_S, description="Seconds between decisions."
    )
    mode: Literal["paper", "survival"] | None = Field(None, description="Decision rule.")

    @field_validator("serotonin", mode="before")
    @classmethod
    def _known_level(cls, value: object) -> object:
        known = ", ".join(f"'{name}'" for name in SEROTONIN_PRESETS)
        if isinstance(value, str) and value not in SEROTONIN_PRESETS:
            raise ValueError(f"unknown serotonin preset '{value}'; known: {known}, or a number in [0, 1]")
        if value is None or isinstance(value, str):
            return value
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
            raise ValueError(f"Expected {known} or a number in [0, 1], actually: {value!r}")
        return value

    @model_validator(mode="after")
    def _one_prior(self) -> PatienceSpec:
        if self.serotonin is not None and self.reward_prior is not None:
            raise ValueError("give either `serotonin` or `reward_prior`, not both")
        return self

    def model(self) -> PatienceModel:
        """The patience model these settings describe (low serotonin when none is given)."""
        return PatienceModel.model_validate(self.model_dump(exclude_none=True))


class ControlSpec(_Section):
    """The `control:` section: how the control loop runs this mission."""

    rate_hz: float = Field(
        10.0, gt=0.0, le=MAX_RATE_HZ, description="Control steps (ticks) per clock second."
    )
    time_limit_s: float = Field(
        3600.0, gt=0.0, le=MAX_TIME_LIMIT_S, description="End the mission after this many seconds."
    )


class RobotSpec(_Section):
    """The `robot:` section: robot settings that belong to the mission."""

    pulses: PulseMap = Field(default_factory=PulseMap, description="RC pulse overrides, µs.")


class MissionHeader(_Section):
    """Every section of a mission file but `tree`."""

    mission: MissionInfo
    world: str | None = Field(
        None,
        min_length=1,
        description="World name, e.g. 'encinitas', 'aldrich' (also one in a BT_NAV_WORLDS folder), or a "
        "world folder's path, relative to this file.",
    )
    route: RouteSpec
    start: StartSpec = Field(
        "route_start",
        description="Where the simulated robot starts: 'route_start' (the world route's start pose), "
        "'first_waypoint' (on it, facing the second), or {lat_deg, lon_deg, heading_deg}.",
    )
    patience: PatienceSpec = Field(default_factory=PatienceSpec)
    control: ControlSpec = Field(default_factory=ControlSpec)
    robot: RobotSpec = Field(default_factory=RobotSpec)

    @field_validator("start", mode="before")
    @classmethod
    def _known_start(cls, value: object) -> object:
        """One message for a start that is neither a rule's name nor a mapping (not one per union member)."""
        if isinstance(value, str) and value not in get_args(StartRule):
            raise ValueError(f"unknown start '{value}'; known: {_START_CHOICES}")
        if not isinstance(value, str | dict | StartPose):
            raise ValueError(f"Expected {_START_CHOICES}, actually: {value!r}")
        return value


class SubtreeHeader(_Section):
    """Every section of a subtree file but `tree`."""

    description: str = Field("", description="What the subtree does.")


@dataclass(frozen=True)
class NodeSpec:
    """One validated node of a tree, with where it was written; includes are already inlined.

    Args:
        node_type: The registry entry that builds it.
        name: The node's (unique) name.
        params: The validated parameters.
        children: Child specs (none for a leaf, one for a decorator).
        location: Where the node's mapping starts.
    """

    node_type: NodeType[Any]
    name: str
    params: BaseModel
    children: tuple[NodeSpec, ...]
    location: SourceLocation

    @property
    def type(self) -> str:
        """The `type:` of the node."""
        return self.node_type.name

    def build(self, context: BuildContext | None = None) -> py_trees.behaviour.Behaviour:
        """Fresh behaviours for this node and its descendants."""
        context = context or BuildContext()
        children = [child.build(context) for child in self.children]
        return self.node_type.build(self.params, self.name, children, context)

    def walk(self, depth: int = 0) -> Iterator[tuple[int, NodeSpec]]:
        """(depth, node) for this node and its descendants, parents first."""
        yield depth, self
        for child in self.children:
            yield from child.walk(depth + 1)

    def to_data(self) -> dict[str, object]:
        """The node as plain data in the file format (parameters as they were written)."""
        data: dict[str, object] = {"type": self.type, "name": self.name}
        data.update(self.params.model_dump(mode="json", exclude_unset=True))
        if self.node_type.kind is NodeKind.DECORATOR:
            data["child"] = self.children[0].to_data()
        elif self.node_type.kind is NodeKind.COMPOSITE:
            data["children"] = [child.to_data() for child in self.children]
        return data


# --------------------------------------------------------------------------------------------------
# JSON Schema


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_"))


_TREE_NODE: Any = ForwardRef("TreeNode")
"""The recursive reference to the node union, resolved by `model_rebuild` in `tree_node_type`."""


_ANNOTATED: Any = Annotated
_LITERAL: Any = Literal
"""Typing forms as values: the node models' types are built at run time from the registry."""


def _node_model(node_type: NodeType[Any]) -> type[BaseModel]:
    fields: dict[str, Any] = {
        "type": (_LITERAL[node_type.name], Field(description=node_type.summary)),
        "name": (str, Field(None, min_length=1, description="Unique node name.")),
    }
    if node_type.kind is NodeKind.COMPOSITE:
        fields["children"] = (
            list.__class_getitem__(_TREE_NODE),
            Field(min_length=1, description="Child nodes, in order."),
        )
    elif node_type.kind is NodeKind.DECORATOR:
        fields["child"] = (_TREE_NODE, Field(description="The decorated node."))
    model: type[BaseModel] = create_model(
        f"{_camel(node_type.name)}Node", __base__=node_type.params, __doc__=node_type.summary, **fields
    )
    return model


def _subtree_model() -> type[BaseModel]:
    model: type[BaseModel] = create_model(
        "SubtreeNode",
        __base__=_Section,
        __doc__="Include the tree of a subtree file.",
        type=(_LITERAL[SUBTREE], Field(description="Include the tree of another file.")),
        name=(str, Field(None, min_length=1, description="Rename the included root node.")),
        file=(str, Field(min_length=1, description="Path relative to this file, inside the trees' root.")),
    )
    return model


def tree_node_type(registry: Registry) -> Any:
    """The union of every node type's model (and `subtree`), discriminated by `type`."""
    models = [_node_model(node_type) for node_type in registry]
    models.append(_subtree_model())
    union: Any = _ANNOTATED[functools.reduce(operator.or_, models), Field(discriminator="type")]
    for model in models:
        model.model_rebuild(_types_namespace={"TreeNode": union})
    return union


def mission_json_schema(registry: Registry) -> dict[str, Any]:
    """The JSON Schema of mission and subtree files, for editors (yaml-language-server).

    Args:
        registry: The node types to offer under `tree`.

    Returns:
        A JSON Schema (draft 2020-12) document.
    """
    node = tree_node_type(registry)
    mission_file = create_model(
        "MissionFile",
        __base__=MissionHeader,
        __doc__="A mission file.",
        tree=(node, Field(description="Tree.")),
    )
    subtree_file = create_model(
        "SubtreeFile",
        __base__=SubtreeHeader,
        __doc__="A subtree file.",
        tree=(node, Field(description="Tree.")),
    )
    body = TypeAdapter(mission_file | subtree_file).json_schema()
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "bt_nav mission or subtree file",
        **body,
    }
