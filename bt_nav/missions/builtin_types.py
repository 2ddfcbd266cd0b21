"""bt_nav's own node types: its behaviours, and py_trees' composites and decorators.

Each entry pairs a parameter model (a behaviour's config, or one of the small models below for
py_trees' nodes) with a builder; `builtin_types` lists them for `bt_nav.missions.registry`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import py_trees
from py_trees.common import OneShotPolicy, ParallelPolicy
from pydantic import Field, model_validator

from bt_nav.behaviours import (
    AdvanceWaypoint,
    AvoidObstacle,
    ChooseShortcut,
    GoToWaypoint,
    MissionComplete,
    ObstacleAhead,
    PatienceTimeout,
    Stop,
)
from bt_nav.behaviours.avoid_obstacle import AvoidObstacleConfig, ObstacleAheadConfig
from bt_nav.behaviours.follow_sidewalk import FollowSidewalkConfig
from bt_nav.behaviours.go_to_waypoint import GoToWaypointConfig
from bt_nav.behaviours.timeout import Timeout, TimeoutConfig
from bt_nav.missions.node_type import BuildContext, NodeKind, NodeType, Params, leaf_type
from bt_nav.tree import create_follow_sidewalk

Behaviour = py_trees.behaviour.Behaviour


# --------------------------------------------------------------------------------------------------
# parameter models of py_trees' own composites and decorators (bt_nav's behaviours carry their configs)


class NoParams(Params):
    """A node type without parameters (only `name`)."""


class MemoryParams(Params):
    """Parameters of `sequence` and `selector`: `memory` has no default, as in py_trees."""

    memory: bool = Field(description="true: resume at the running child; false: re-tick from the first.")


ParallelPolicyName = Literal["success_on_all", "success_on_one", "success_on_selected"]


class ParallelParams(Params):
    """Parameters of `parallel`: the policy, and `synchronise` except for `success_on_one`."""

    policy: ParallelPolicyName = Field(description="When the parallel succeeds.")
    synchronise: bool | None = Field(None, description="Stop ticking children that already succeeded.")
    selected: list[str] | None = Field(None, description="Child names for `success_on_selected`.")

    @model_validator(mode="after")
    def _policy_fields(self) -> ParallelParams:
        if self.policy == "success_on_one" and self.synchronise is not None:
            raise ValueError("`synchronise` does not apply to policy 'success_on_one'")
        if self.policy != "success_on_one" and self.synchronise is None:
            raise ValueError(f"policy '{self.policy}' needs `synchronise: true` or `synchronise: false`")
        if (self.policy == "success_on_selected") != (self.selected is not None):
            raise ValueError(
                "`selected` (child names) goes with policy 'success_on_selected', and only there"
            )
        return self


class RetryParams(Params):
    """Parameters of `retry`."""

    num_failures: int = Field(ge=1, description="Failures of the child tolerated before failing.")


class RepeatParams(Params):
    """Parameters of `repeat`."""

    num_success: int = Field(ge=1, description="Successes of the child needed to succeed.")


class OneShotParams(Params):
    """Parameters of `one_shot`."""

    policy: Literal["on_completion", "on_successful_completion"] = Field(
        description="Latch on any completion, or only on success."
    )


# --------------------------------------------------------------------------------------------------
# builders


def _only_child(children: Sequence[Behaviour]) -> Behaviour:
    (child,) = children
    return child


def _build_parallel(p: ParallelParams, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
    policy: ParallelPolicy.Base
    if p.policy == "success_on_one":
        policy = ParallelPolicy.SuccessOnOne()
    elif p.policy == "success_on_all":
        policy = ParallelPolicy.SuccessOnAll(synchronise=bool(p.synchronise))
    else:
        chosen = [kid for kid in kids if kid.name in (p.selected or [])]
        policy = ParallelPolicy.SuccessOnSelected(chosen, synchronise=bool(p.synchronise))
    return py_trees.composites.Parallel(name, policy, list(kids))


def _check_selected(p: ParallelParams, child_names: Sequence[str]) -> str | None:
    unknown = [name for name in p.selected or [] if name not in child_names]
    if unknown:
        return (
            f"`selected` names no child called {', '.join(repr(n) for n in unknown)}; children: {child_names}"
        )
    return None


def _plain_leaf(
    name: str, make: Callable[[str], Behaviour], default_name: str, summary: str
) -> NodeType[NoParams]:
    return leaf_type(name, NoParams, lambda node_name, _, __: make(node_name), default_name, summary)


def _follow_sidewalk(name: str, config: FollowSidewalkConfig, ctx: BuildContext) -> Behaviour:
    return create_follow_sidewalk(config, pulses=ctx.pulses, name=name)  # the node expands to a subtree


def _leaf_types() -> list[NodeType[Any]]:
    return [
        leaf_type("go_to_waypoint", GoToWaypointConfig, lambda n, p, ctx: GoToWaypoint(n, p, ctx.pulses),
                  "GoToWaypoint", "Drive to the current target by GPS bearing; SUCCESS on arrival."),
        leaf_type("follow_sidewalk", FollowSidewalkConfig, _follow_sidewalk, "FollowSidewalk",
                  "Keep to the sidewalk with the camera, segmenter and DQN toward the target; "
                  "FAILURE in shortcut mode."),
        leaf_type("obstacle_ahead", ObstacleAheadConfig, lambda n, p, _: ObstacleAhead(n, p), "ObstacleAhead",
                  "SUCCESS while a sonar reads closer than the threshold, else FAILURE."),
        leaf_type("avoid_obstacle", AvoidObstacleConfig, lambda n, p, ctx: AvoidObstacle(n, p, ctx.pulses),
                  "AvoidObstacle", "The sonar reflex: stop or swerve, RUNNING while an obstacle is close."),
        _plain_leaf("choose_shortcut", ChooseShortcut, "ChooseShortcut",
                    "Skip to a random later waypoint."),
        _plain_leaf("advance_waypoint", AdvanceWaypoint, "AdvanceWaypoint",
                    "Record arrival, target the next."),
        _plain_leaf("mission_complete", MissionComplete, "MissionComplete",
                    "SUCCESS once the route is done."),
        _plain_leaf("stop", Stop, "Stop", "Command neutral throttle and steering."),
    ]  # fmt: skip


def _composite_types() -> list[NodeType[Any]]:
    def sequence(p: MemoryParams, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
        return py_trees.composites.Sequence(name, memory=p.memory, children=list(kids))

    def selector(p: MemoryParams, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
        return py_trees.composites.Selector(name, memory=p.memory, children=list(kids))

    return [
        NodeType("sequence", MemoryParams, sequence, NodeKind.COMPOSITE, "Sequence",
                 "Tick children in order until one does not succeed."),
        NodeType("selector", MemoryParams, selector, NodeKind.COMPOSITE, "Selector",
                 "Tick children in priority order until one does not fail."),
        NodeType("parallel", ParallelParams, _build_parallel, NodeKind.COMPOSITE, "Parallel",
                 "Tick all children every tick; succeed by policy.", _check_selected),
    ]  # fmt: skip


_STATUS_DECORATORS: dict[str, tuple[type[py_trees.decorators.Decorator], str]] = {
    "inverter": (py_trees.decorators.Inverter, "Swap SUCCESS and FAILURE."),
    "success_is_failure": (py_trees.decorators.SuccessIsFailure, "Report SUCCESS as FAILURE."),
    "failure_is_success": (py_trees.decorators.FailureIsSuccess, "Report FAILURE as SUCCESS."),
    "failure_is_running": (py_trees.decorators.FailureIsRunning, "Report FAILURE as RUNNING."),
    "running_is_failure": (py_trees.decorators.RunningIsFailure, "Report RUNNING as FAILURE."),
    "running_is_success": (py_trees.decorators.RunningIsSuccess, "Report RUNNING as SUCCESS."),
    "success_is_running": (py_trees.decorators.SuccessIsRunning, "Report SUCCESS as RUNNING."),
    "pass_through": (py_trees.decorators.PassThrough, "Report the child's status unchanged."),
}


def _status_decorator(
    name: str, cls: type[py_trees.decorators.Decorator], summary: str
) -> NodeType[NoParams]:
    def build(_: NoParams, node_name: str, kids: Sequence[Behaviour], __: BuildContext) -> Behaviour:
        return cls(name=node_name, child=_only_child(kids))

    return NodeType(name, NoParams, build, NodeKind.DECORATOR, cls.__name__, summary)


def _counting_decorators() -> list[NodeType[Any]]:
    def timeout(p: TimeoutConfig, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
        return Timeout(_only_child(kids), p, name)

    def retry(p: RetryParams, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
        return py_trees.decorators.Retry(name, _only_child(kids), p.num_failures)

    def repeat(p: RepeatParams, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
        return py_trees.decorators.Repeat(name, _only_child(kids), p.num_success)

    def one_shot(p: OneShotParams, name: str, kids: Sequence[Behaviour], _: BuildContext) -> Behaviour:
        policy = (
            OneShotPolicy.ON_COMPLETION
            if p.policy == "on_completion"
            else OneShotPolicy.ON_SUCCESSFUL_COMPLETION
        )
        return py_trees.decorators.OneShot(name, _only_child(kids), policy)

    def patience(_: NoParams, name: str, kids: Sequence[Behaviour], ctx: BuildContext) -> Behaviour:
        return PatienceTimeout(child=_only_child(kids), model=ctx.patience, name=name)

    return [
        NodeType("patience_timeout", NoParams, patience, NodeKind.DECORATOR, "PatienceTimeout",
                 "Fail the child when patience (the mission's serotonin level) runs out.",
                 shared_params=lambda ctx: ctx.patience),
        NodeType("timeout", TimeoutConfig, timeout, NodeKind.DECORATOR, "Timeout",
                 "Fail the child after `duration_s` clock seconds of RUNNING."),
        NodeType("retry", RetryParams, retry, NodeKind.DECORATOR, "Retry",
                 "Re-run a failing child up to `num_failures` times."),
        NodeType("repeat", RepeatParams, repeat, NodeKind.DECORATOR, "Repeat",
                 "Re-run a succeeding child until `num_success` successes."),
        NodeType("one_shot", OneShotParams, one_shot, NodeKind.DECORATOR, "OneShot",
                 "Run the child to completion once, then keep reporting that result."),
    ]  # fmt: skip


def builtin_types() -> list[NodeType[Any]]:
    """Every node type bt_nav defines itself, leaves first."""
    types = [*_leaf_types(), *_composite_types(), *_counting_decorators()]
    return types + [
        _status_decorator(name, cls, summary) for name, (cls, summary) in _STATUS_DECORATORS.items()
    ]
