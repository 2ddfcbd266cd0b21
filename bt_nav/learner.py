"""Online DQN learning beside the tree: road following publishes transitions, this observer learns.

`FollowSidewalk` with `learn: true` writes each decision's `RoadTransition` (the previous observation,
the action held since, the new observation, its road mask and the route progress since) to
`/road/transition`; it never trains inside `update()`. The `OnlineLearner` is a control-loop observer:
after every step it reads that key and, for a new transition, rewards it with the training env's
reward (`bt_nav.policies.road.RoadReward`): on the road when the mask covers the robot's path, plus the
metres it came closer to its waypoint by GPS. It stores the transition, takes the agent's gradient step
and logs `dqn_update`. The behaviour registers the learner through `setup(add_observer=...)`, which the
control loop (and `BehaviourHarness`) pass; with `save_model` it writes the weights when the run ends.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import py_trees
from py_trees.common import Access

from bt_nav.blackboard import keys
from bt_nav.blackboard.events import MISSION_END, Event, EventLog
from bt_nav.policies.dqn import DQNAgent, FloatArray, Observation, footprint_on_road
from bt_nav.policies.road import RoadReward


@dataclass(frozen=True, slots=True)
class RoadTransition:
    """One step of road following to learn from.

    Args:
        obs: The observation the action was chosen on.
        action: The action held since.
        next_obs: The observation of the next decision.
        mask: The next decision's newest downsampled road mask.
        progress_m: How much closer the fixes put the robot to its waypoint over the action, metres.
        time_s: Clock time of the next decision.
        source: The behaviour that published it.
    """

    obs: Observation
    action: int
    next_obs: Observation
    mask: FloatArray
    progress_m: float
    time_s: float
    source: str


class OnlineLearner:
    """A control-loop observer that trains the road DQN on the transitions road following publishes.

    A transition whose mask finds the robot's path off the road ends the episode: road following
    then searches for the road or hands over, and its next transition starts afresh.

    Args:
        agent: The DQN to train (the same object the behaviour acts with).
        name: The blackboard client's name.
        reward: The reward (the training env's by default).
        save_to: Checkpoint to write the weights to when the mission ends (None: not saved).
    """

    def __init__(
        self,
        agent: DQNAgent,
        name: str = "OnlineLearner",
        reward: RoadReward | None = None,
        save_to: Path | None = None,
    ) -> None:
        self.agent = agent
        self.reward = reward or RoadReward()
        self.save_to = save_to
        self.board = py_trees.blackboard.Client(name=name)
        self.board.register_key(keys.ROAD_TRANSITION, access=Access.READ)
        self.board.register_key(keys.EVENTS, access=Access.WRITE)  # appends dqn_update
        self._learned: RoadTransition | None = None

    def on_event(self, event: Event) -> None:
        """Write the weights when the mission ends (however it ends), if a checkpoint path was given."""
        if event.name == MISSION_END and self.save_to is not None:
            self.agent.save(self.save_to)

    def on_step(self, step: object) -> None:
        """Learn from the transition published during this step, if there is a new one."""
        if not self.board.exists(keys.ROAD_TRANSITION):
            return
        transition: RoadTransition | None = self.board.get(keys.ROAD_TRANSITION)
        if transition is None or transition is self._learned:
            return
        self._learned = transition
        on_road = footprint_on_road(transition.mask)
        reward = self.reward(on_road, transition.progress_m)
        self.agent.observe(transition.obs, transition.action, reward, transition.next_obs, not on_road)
        log: EventLog = self.board.get(keys.EVENTS)
        log.emit(transition.time_s, "dqn_update", behaviour=transition.source, reward=round(reward, 3),
                 epsilon=self.agent.epsilon)  # fmt: skip
