"""The paper's protocol as data: conditions, trials per set, seeds, and the trials they expand to.

Each condition is one row of the paper's experiments (docs/design.md#results-of-the-paper): a mission
file, a serotonin level, and the number of trials that made one set in the field (6 at Encinitas, 4 at
Aldrich, 1 with road following). A set is repeated over N seeds ("repetitions"). The seed of (repetition,
trial) comes from a hash of the condition's seed group, so it is the same in every process and for every
worker count, and conditions that share a group (low and high serotonin in one park) see the same
simulated noise: a paired, common-random-numbers comparison.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from bt_nav.errors import ConfigError
from bt_nav.sim.robot_file import (
    DEFAULT_ROBOT_FILE,
    ROBOT_FILES,
    RouteSet,
    load_robot_file,
    load_robot_option,
    robot_file,
)

DEFAULT_TREES = Path("trees")
"""Where the shipped mission files live (relative to the repository root)."""


@dataclass(frozen=True, slots=True)
class Condition:
    """One experimental condition of the paper.

    Args:
        key: Short name used in tables and file names (``encinitas_low``).
        title: Human-readable label.
        mission_file: Mission file name inside the trees folder.
        world: The world it runs in.
        serotonin: The serotonin label (``low``/``high``) as the report shows it.
        trials_per_set: Trials that made one set in the paper.
        seed_group: Conditions with the same group share seeds (paired comparison).
    """

    key: str
    title: str
    mission_file: str
    world: str
    serotonin: str
    trials_per_set: int
    seed_group: str

    def mission_path(self, trees: Path = DEFAULT_TREES) -> Path:
        """The mission file of this condition inside `trees`."""
        return trees / self.mission_file


ENCINITAS_LOW = Condition(
    "encinitas_low", "Encinitas, low 5-HT", "encinitas_low.yaml", "encinitas", "low", 6, "encinitas"
)
ENCINITAS_HIGH = Condition(
    "encinitas_high", "Encinitas, high 5-HT", "encinitas_high.yaml", "encinitas", "high", 6, "encinitas"
)
ALDRICH_HIGH = Condition(
    "aldrich_high", "Aldrich, high 5-HT", "aldrich_high.yaml", "aldrich", "high", 4, "aldrich"
)
ALDRICH_ROAD = Condition(
    "aldrich_road_following",
    "Aldrich, road following",
    "aldrich_road_following.yaml",
    "aldrich",
    "high",
    1,
    "aldrich",
)

PAPER_CONDITIONS: tuple[Condition, ...] = (ENCINITAS_LOW, ENCINITAS_HIGH, ALDRICH_HIGH, ALDRICH_ROAD)
"""The paper's four experiments, in the order of its results section."""


@dataclass(frozen=True, slots=True)
class Overrides:
    """Changes to a mission for one trial (None: as the mission file says).

    Args:
        serotonin: A serotonin level in [0, 1] or ``low``/``high``.
        time_limit_s: Mission time limit, clock seconds.
        rate_hz: Control rate.
        arrival_radius_m: Arrival radius of every `go_to_waypoint` node.
        gps_scale: Factor on the world's GPS error sigma (bias and white noise), everywhere.
        spacing_m: Resample the route to waypoints about this far apart along it.
        speed_scale: The robot's speed scale (`RobotConfig.speed_scale`) instead of the calibrated one.
        surface_loss_scale: The robot's factor on the surfaces' speed losses
            (`RobotConfig.surface_loss_scale`) instead of the calibrated one.
        steering_mix: The robot's steering mix (`RobotConfig.steering_mix`, its turn rate), as a robot
            file fitted on recorded runs sets it (`bt-nav experiment calibrate --from-runs`).
        route_variant: Drive the variant ``<route>_<variant>`` of the mission's route (``paper_spacing``:
            the paper's 50-60 m spacing drawn along the same sidewalks, `bt_nav.sim.route_geometry`).
    """

    serotonin: str | None = None
    time_limit_s: float | None = None
    rate_hz: float | None = None
    arrival_radius_m: float | None = None
    gps_scale: float | None = None
    spacing_m: float | None = None
    speed_scale: float | None = None
    surface_loss_scale: float | None = None
    route_variant: str | None = None
    steering_mix: float | None = None

    @property
    def robot_changes(self) -> dict[str, float]:
        """The `RobotConfig` fields these overrides set (empty: the shipped robot)."""
        fields = {
            "speed_scale": self.speed_scale,
            "surface_loss_scale": self.surface_loss_scale,
            "steering_mix": self.steering_mix,
        }
        return {name: value for name, value in fields.items() if value is not None}


@dataclass(frozen=True, slots=True)
class TrialSpec:
    """One trial to run: which mission, which repetition and trial, its seed and its overrides.

    Args:
        condition: The condition's key.
        mission_path: The mission file.
        world: The world's name (for the CSV).
        serotonin: The serotonin label for the CSV (the override's when given).
        repetition: Index of the repeated set (0-based).
        trial: Index of the trial within the set (0-based).
        seed: The trial's seed.
        overrides: Changes to the mission.
        record_track: Keep the true track (for figures of sample trials).
        label: Extra column for sweeps (the swept value), empty otherwise.
    """

    condition: str
    mission_path: Path
    world: str
    serotonin: str
    repetition: int
    trial: int
    seed: int
    overrides: Overrides = field(default_factory=Overrides)
    record_track: bool = False
    label: str = ""


ROUTE_SETS: dict[RouteSet, str | None] = {"lab": None, "paper": "paper_spacing"}
"""`--routes` choices (`RouteSet`): the lab's recorded routes, or their paper-spacing variants."""


def route_set(routes: str) -> RouteSet:
    """A `--routes` choice checked (``lab`` or ``paper``).

    Raises:
        ConfigError: Any other name.
    """
    for known in ROUTE_SETS:
        if routes == known:
            return known
    raise ConfigError(f"Expected `--routes` to be one of {', '.join(ROUTE_SETS)}, actually: {routes!r}")


def route_variant(routes: str) -> str | None:
    """The `Overrides.route_variant` of a `--routes` choice (``lab`` or ``paper``)."""
    return ROUTE_SETS[route_set(routes)]


def on_routes(routes: str, base: Overrides | None = None, robot: Path | None = None) -> Overrides:
    """`base` driving the route set `routes` with the robot of data file `robot`.

    `robot` None: the robot calibrated on those routes (for the lab routes, the default one: no change).
    The file's speed scale and loss scale are taken, and its steering mix where the file sets one.

    Raises:
        ConfigError: An unknown route set, a missing robot file, or a robot file with bad values.
    """
    chosen = route_set(routes)
    changes = dataclasses.replace(base or Overrides(), route_variant=ROUTE_SETS[chosen])
    if robot is None and ROBOT_FILES[chosen] == DEFAULT_ROBOT_FILE:
        return changes
    path = robot or robot_file(ROBOT_FILES[chosen])
    if robot is None and not path.is_file():
        raise ConfigError(
            f"Expected a robot calibrated on the {routes} routes, actually: '{path}' does not exist; "
            f"`bt-nav experiment calibrate --routes {routes}` writes it, or name a robot file with `--robot`"
        )
    fitted = load_robot_option(path)
    turn = fitted.steering_mix if "steering_mix" in fitted.model_fields_set else None
    return dataclasses.replace(
        changes,
        speed_scale=fitted.speed_scale,
        surface_loss_scale=fitted.surface_loss_scale,
        steering_mix=turn,
    )


def calibrated_on(routes: str, robot: Path | None) -> bool:
    """Whether robot data file `robot` (None: the route set's own) says it was calibrated on `routes`."""
    path = robot or robot_file(ROBOT_FILES[route_set(routes)])
    return path.is_file() and load_robot_file(path).calibrated_on == routes


def trial_seed(seed_group: str, repetition: int, trial: int) -> int:
    """The seed of one trial: a stable 63-bit hash of (group, repetition, trial), never `hash()`."""
    digest = hashlib.blake2b(f"{seed_group}/{repetition}/{trial}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") >> 1


def available_conditions(
    conditions: Iterable[Condition] = PAPER_CONDITIONS, trees: Path = DEFAULT_TREES
) -> tuple[tuple[Condition, ...], tuple[Condition, ...]]:
    """Split conditions into those whose mission file exists and those whose file is missing."""
    present = tuple(c for c in conditions if c.mission_path(trees).is_file())
    missing = tuple(c for c in conditions if not c.mission_path(trees).is_file())
    return present, missing


def expand(
    conditions: Sequence[Condition],
    seeds: int,
    trees: Path = DEFAULT_TREES,
    overrides: Overrides | None = None,
    tracks_per_condition: int = 1,
) -> list[TrialSpec]:
    """Every trial of `seeds` repetitions of each condition's set, in a fixed order.

    Args:
        conditions: The conditions to run (their mission files must exist).
        seeds: Repetitions of each condition's set of trials.
        trees: The folder holding the mission files.
        overrides: Changes applied to every trial.
        tracks_per_condition: The first this many trials of each condition keep their track.
    """
    if seeds < 1:
        raise ConfigError(f"Expected `seeds` >= 1, actually: {seeds}")
    changes = overrides or Overrides()
    specs: list[TrialSpec] = []
    for condition in conditions:
        serotonin = changes.serotonin or condition.serotonin
        for repetition in range(seeds):
            for trial in range(condition.trials_per_set):
                number = repetition * condition.trials_per_set + trial
                specs.append(
                    TrialSpec(
                        condition=condition.key,
                        mission_path=condition.mission_path(trees),
                        world=condition.world,
                        serotonin=serotonin,
                        repetition=repetition,
                        trial=trial,
                        seed=trial_seed(condition.seed_group, repetition, trial),
                        overrides=changes,
                        record_track=number < tracks_per_condition,
                    )
                )
    return specs
