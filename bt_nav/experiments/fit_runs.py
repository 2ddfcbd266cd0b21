"""`experiment calibrate --from-runs`: the simulated robot's parameters fitted on a user's own recorded runs.

Each parameter is fitted where the runs identify it, from their straight stretches and turns
(`bt_nav.experiments.run_stretches`), with the simulator's own speed law so that a simulation with the
fitted values drives the stretches at the speeds recorded (docs/calibration.md#fitted-on-recorded-runs):

- `speed_scale` s: over the straight stretches on paving, sum w v = sum w g(s), v a stretch's recorded
  speed, g the simulator's ground speed for its command (the pulse curve times s, the surface's cap, the
  slope's factor, less slip) and w its precision (1 / the variance the world's GPS model gives v).
- `surface_loss_scale` L: given s, the same equality over the stretches off paving, whose speed L lowers
  through each surface's kept share ``1 - L (1 - speed_factor)``.
- `steering_mix` m: the precision-weighted least-squares fit of each turn's recorded course change to
  the one its commands give, s x the pulse curve's yaw rate at m x the surface's turn efficiency x the
  time each was held.
- the GPS error's scale k: the squared residuals of fixes about straight-line fits = k² x what the world's
  GPS model expects of them (not a robot parameter: reported, not written to the robot file).

Intervals are percentile bootstraps over blocks of time (`bt_nav.experiments.run_stretches.BLOCK_TAUS`
correlation times of the GPS error, so pieces that share the error are drawn together): every parameter
is refitted in each of `RESAMPLES` resamples, drawn from a fixed seed so that a fit repeats exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from bt_nav.experiments.fit_turns import fit_turn_rate
from bt_nav.experiments.gps_scatter import Scatter
from bt_nav.experiments.run_reader import RecordedRun
from bt_nav.experiments.run_stretches import RunPieces, Stretch, Turn, run_pieces
from bt_nav.experiments.stats import CONFIDENCE, Estimate
from bt_nav.sim.robot import RobotConfig, slope_factor
from bt_nav.sim.world_model import FloatArray, WorldModel

RESAMPLES = 1000
"""Bootstrap resamples behind each interval."""
BOOTSTRAP_SEED = 30
"""Seed of the bootstrap's resampling, so the same runs always give the same intervals."""
MIN_PAVED_S = 20.0
"""Least straight driving on paving (summed over stretches) that identifies the speed scale, s."""
MIN_UNPAVED_S = 20.0
"""Least straight driving off paving that identifies the loss scale, s."""
MIN_TURNS = 3
"""Fewest turns that identify the steering mix."""
MAX_FIX_SPACING_S = 2.0
"""Sparsest fixes (median spacing) whose scatter about a line still shows the GPS error, s."""
MIN_GPS_DOF = 30
"""Fewest residual degrees of freedom (fixes less two per line) for the GPS error's scale."""
_BISECTIONS = 60
"""Halvings of the bracket: 2^-60 of it, far below any interval."""


@dataclass(frozen=True, slots=True)
class Fitted:
    """One parameter as the runs give it.

    Args:
        name: The parameter (a `RobotConfig` field, or ``gps_scale``).
        estimate: The fitted value with its interval; None where the runs do not identify it.
        basis: What identified it, or why the runs cannot.
    """

    name: str
    estimate: Estimate | None
    basis: str


@dataclass(frozen=True, slots=True)
class RunsFit:
    """What the fit found.

    Args:
        runs: The runs, in the order given.
        pieces: What each run gave (stretches, turns).
        parameters: speed scale, loss scale, steering mix, GPS scale, in that order.
        robot: The robot to write: the fitted values, the current ones where the runs identify none.
    """

    runs: tuple[RecordedRun, ...]
    pieces: tuple[RunPieces, ...]
    parameters: tuple[Fitted, ...]
    robot: RobotConfig


def ground_speed(
    scale: FloatArray | float, loss: FloatArray | float, stretches: StretchTable, robot: RobotConfig
) -> FloatArray:
    """The simulator's settled ground speed on each stretch (`bt_nav.sim.robot.ground_target` less slip).

    `scale` and `loss` may hold one value per resample: the result then has a row per resample.
    """
    kept = 1.0 - np.asarray(loss)[..., None] * (1.0 - stretches.factor)
    commanded = np.asarray(scale)[..., None] * stretches.unit_speed * kept
    capped = np.minimum(np.maximum(commanded, -stretches.cap), stretches.cap)
    speed: FloatArray = capped * slope_factor(stretches.grade, robot) * (1.0 - stretches.slip)
    return speed


@dataclass(frozen=True, slots=True)
class StretchTable:
    """The stretches as arrays: what the speed law and the fits read of them."""

    block: FloatArray
    duration: FloatArray
    precision: FloatArray
    speed: FloatArray
    unit_speed: FloatArray
    factor: FloatArray
    cap: FloatArray
    slip: FloatArray
    grade: FloatArray

    @classmethod
    def of(cls, stretches: Sequence[Stretch]) -> StretchTable:
        def column(values: Sequence[float]) -> FloatArray:
            return np.array(values, dtype=float)

        return cls(
            block=column([s.block for s in stretches]),
            duration=column([s.duration_s for s in stretches]),
            precision=column([1.0 / s.speed_variance for s in stretches]),
            speed=column([s.speed_mps for s in stretches]),
            unit_speed=column([s.unit_speed_mps for s in stretches]),
            factor=column([s.surface.speed_factor for s in stretches]),
            cap=column([s.surface.max_speed_mps for s in stretches]),
            slip=column([s.surface.slip for s in stretches]),
            grade=column([s.grade for s in stretches]),
        )

    def subset(self, keep: np.ndarray[tuple[int], np.dtype[np.bool_]]) -> StretchTable:
        """The stretches where `keep` holds."""
        return StretchTable(*(getattr(self, name)[keep] for name in self.__dataclass_fields__))


def _bisect(
    gap: Callable[[FloatArray], FloatArray], low: float, high: float, rows: int, rising: bool
) -> FloatArray:
    """Per row, the root of a monotone `gap` in [low, high] (the nearer end where it has none there)."""
    lo, hi = np.full(rows, low), np.full(rows, high)
    for _ in range(_BISECTIONS):
        middle = 0.5 * (lo + hi)
        above = (gap(middle) > 0.0) == rising  # the root lies below the middle
        hi, lo = np.where(above, middle, hi), np.where(above, lo, middle)
    root: FloatArray = 0.5 * (lo + hi)
    return root


def fit_speed_scale(weights: FloatArray, paved: StretchTable, robot: RobotConfig) -> FloatArray:
    """Per row of stretch weights, the speed scale at which simulated and recorded paved speeds balance."""
    recorded = weights @ (paved.precision * paved.speed)

    def gap(scale: FloatArray) -> FloatArray:
        simulated: FloatArray = np.sum(
            weights * paved.precision * ground_speed(scale, 0.0, paved, robot), axis=1
        )
        return simulated - recorded

    return _bisect(gap, 1e-3, 10.0, len(weights), rising=True)


def fit_loss_scale(
    weights: FloatArray, scale: FloatArray, unpaved: StretchTable, robot: RobotConfig, most: float
) -> FloatArray:
    """Per row, the loss scale (at that row's speed scale) at which the same holds off paving."""
    recorded = weights @ (unpaved.precision * unpaved.speed)

    def gap(loss: FloatArray) -> FloatArray:
        simulated = np.sum(weights * unpaved.precision * ground_speed(scale, loss, unpaved, robot), axis=1)
        result: FloatArray = simulated - recorded
        return result

    return _bisect(gap, 0.0, most, len(weights), rising=False)


def _interval(point: float, resampled: FloatArray, blocks: int) -> Estimate:
    """The estimate with its percentile interval; `n` is the blocks of time it rests on."""
    low, high = np.percentile(resampled, [50.0 * (1.0 - CONFIDENCE), 50.0 * (1.0 + CONFIDENCE)])
    return Estimate(point, float(low), float(high), blocks, f"block bootstrap ({RESAMPLES} resamples)")


def fit_runs(runs: Sequence[RecordedRun], worlds: Sequence[WorldModel], robot: RobotConfig) -> RunsFit:
    """Fit speed scale, loss scale, steering mix and GPS scale where the runs identify them.

    Args:
        runs: The recorded runs.
        worlds: The world each was driven in (its surface map and GPS model).
        robot: The current robot: its pulse curve and other fields, and the values kept where the runs
            identify none.
    """
    pieces: list[RunPieces] = []
    for run, world in zip(runs, worlds, strict=True):
        pieces.append(run_pieces(run, world, robot, sum(p.blocks for p in pieces)))
    everything = StretchTable.of([s for p in pieces for s in p.stretches])
    turns = [t for p in pieces for t in p.turns]
    block_rows = _resamples(sum(p.blocks for p in pieces), np.random.default_rng(BOOTSTRAP_SEED))
    paved = everything.subset(everything.factor == 1.0)
    unpaved = everything.subset(everything.factor < 1.0)
    speed, scales = _speed(paved, block_rows, robot)
    loss = _loss(unpaved, block_rows, scales, worlds, robot)
    turn = _turn(turns, block_rows, scales, robot, sum(p.turning_commands for p in pieces))
    gps = _gps([c for p in pieces for c in p.scatter], block_rows, pieces)
    values = {f.name: f.estimate.mean for f in (speed, loss, turn) if f.estimate is not None}
    return RunsFit(tuple(runs), tuple(pieces), (speed, loss, turn, gps), robot.model_copy(update=values))


def _resamples(units: int, rng: np.random.Generator) -> FloatArray:
    """How often each unit is drawn: a row of ones (the data as they are), then `RESAMPLES` bootstrap rows."""
    draws = (
        [np.bincount(rng.integers(0, units, units), minlength=units) for _ in range(RESAMPLES)]
        if units
        else []
    )
    rows: FloatArray = np.vstack([np.ones(units), *draws]) if units else np.ones((RESAMPLES + 1, 0))
    return rows


def _rows(block_rows: FloatArray, blocks: Sequence[float] | FloatArray) -> FloatArray:
    """Each piece's weight in each resample: how often its block was drawn."""
    rows: FloatArray = block_rows[:, np.asarray(blocks, dtype=int)]
    return rows


def _speed(
    paved: StretchTable, block_rows: FloatArray, robot: RobotConfig
) -> tuple[Fitted, FloatArray | None]:
    seconds = float(paved.duration.sum())
    if seconds < MIN_PAVED_S:
        reason = f"only {seconds:.0f} s of straight driving confidently on paving; {MIN_PAVED_S:.0f} s needed"
        if seconds == 0.0:
            reason = "no straight driving confidently on paving"
        return Fitted("speed_scale", None, f"not identifiable ({reason} in these runs)"), None
    scales = fit_speed_scale(_rows(block_rows, paved.block), paved, robot)
    count = len(set(paved.block.tolist()))
    basis = f"{seconds:.0f} s of straight driving on paving in {len(paved.duration)} stretches"
    return Fitted("speed_scale", _interval(float(scales[0]), scales[1:], count), basis), scales


def _loss(
    unpaved: StretchTable,
    block_rows: FloatArray,
    scales: FloatArray | None,
    worlds: Sequence[WorldModel],
    robot: RobotConfig,
) -> Fitted:
    seconds = float(unpaved.duration.sum())
    if seconds < MIN_UNPAVED_S:
        reason = (
            f"only {seconds:.0f} s of straight driving confidently off paving; {MIN_UNPAVED_S:.0f} s needed"
        )
        if seconds == 0.0:
            reason = "no driving off paving"
        return Fitted("surface_loss_scale", None, f"not identifiable ({reason} in these runs)")
    if scales is None:
        reason = "it scales a loss against the paved speed, which these runs do not identify"
        return Fitted("surface_loss_scale", None, f"not identifiable ({reason})")
    factors = [c.speed_factor for world in worlds for c in world.terrain_classes if c.speed_factor < 1.0]
    most = 0.999 / (1.0 - min(factors))  # every surface keeps some speed
    losses = fit_loss_scale(_rows(block_rows, unpaved.block), scales, unpaved, robot, most)
    count = len(set(unpaved.block.tolist()))
    basis = f"{seconds:.0f} s of straight driving off paving in {len(unpaved.duration)} stretches"
    return Fitted("surface_loss_scale", _interval(float(losses[0]), losses[1:], count), basis)


def _turn(
    turns: Sequence[Turn],
    block_rows: FloatArray,
    scales: FloatArray | None,
    robot: RobotConfig,
    commands: int,
) -> Fitted:
    if commands == 0:
        return Fitted("steering_mix", None, "not identifiable (no turning commands in these runs)")
    if len(turns) < MIN_TURNS:
        reason = f"only {len(turns)} turn(s) of 30 degrees or more between straight commands on one surface"
        return Fitted("steering_mix", None, f"not identifiable ({reason} in these runs; {MIN_TURNS} needed)")
    if scales is None:
        reason = "a turn rate is a wheel speed difference, and these runs do not identify the speed scale"
        return Fitted("steering_mix", None, f"not identifiable ({reason})")
    point, mixes = fit_turn_rate(turns, _rows(block_rows, [t.block for t in turns]), scales, robot)
    degrees = float(np.degrees(sum(abs(t.course_change_rad) for t in turns)))
    basis = f"{len(turns)} turns between straight commands, {degrees:.0f} degrees in all"
    return Fitted("steering_mix", _interval(point, mixes, len({t.block for t in turns})), basis)


def _gps(scatter: Sequence[Scatter], block_rows: FloatArray, pieces: Sequence[RunPieces]) -> Fitted:
    spacing = float(np.median([p.fix_spacing_s for p in pieces]))
    if spacing > MAX_FIX_SPACING_S:
        reason = (
            f"fixes too sparse: one every {spacing:.1f} s, and their scatter about a line needs one every "
        )
        return Fitted("gps_scale", None, f"not identifiable ({reason}{MAX_FIX_SPACING_S:.0f} s or less)")
    fixes = sum(c.fixes for c in scatter)
    if fixes - 2 * len(scatter) < MIN_GPS_DOF:
        reason = (
            f"only {fixes} fixes under straight commands; the scatter needs {MIN_GPS_DOF} degrees of freedom"
        )
        return Fitted("gps_scale", None, f"not identifiable ({reason})")
    blocks = [c.block for c in scatter]
    weights = _rows(block_rows, blocks)
    residual = np.array([c.residual_m2 for c in scatter])
    expected = np.array([c.expected_m2 for c in scatter])
    scales = np.sqrt((weights @ residual) / (weights @ expected))
    basis = f"the scatter of {fixes} fixes under straight commands about their lines"
    return Fitted("gps_scale", _interval(float(scales[0]), scales[1:], len(set(blocks))), basis)
