"""Neuromodulated patience: p(wait|t) from a Bayesian decision model (docs/design.md#the-patience-model).

The robot believes its arrival time is normal(mu, sigma). Its posterior that arrival is still coming,
P(t), is scaled by a reward prior p that stands for the serotonin level; a softmax of P(t) gives the
chance to keep waiting through each second, and their product is the survival curve S(t) = p(wait|t).
Everything is computed in log space, so S stays exact far into its tail.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from scipy.special import log_ndtr

from bt_nav.errors import ConfigError

SEROTONIN_PRESETS: dict[str, float] = {"low": 0.0, "high": 1.0}
"""Named serotonin levels: `low` gives the reward prior 0.50, `high` gives 0.95."""

# Every decision instant is kept for the log, one per interval on target: 0.1 s bounds them to
# 36,000 an hour (the paper decides once a second; 1e-9 s filled memory without end).
MIN_DECISION_INTERVAL_S = 0.1
MAX_DECISION_INTERVAL_S = 3600.0
_P_AT_ZERO_SEROTONIN = 0.50
_P_PER_SEROTONIN = 0.45

FloatArray = npt.NDArray[np.float64]


def reward_prior_for(serotonin: float) -> float:
    """Map a serotonin level in [0, 1] to the reward prior p = 0.50 + 0.45 * level."""
    return _P_AT_ZERO_SEROTONIN + _P_PER_SEROTONIN * serotonin


class PatienceModel(BaseModel):
    """Parameters of p(wait|t). Give either `reward_prior` or `serotonin` (or neither: low).

    Args:
        mu_s: Mean of the expected arrival time, in seconds.
        sigma_s: Standard deviation of the expected arrival time, in seconds (> 0).
        beta: Softmax inverse temperature of the per-second wait decision.
        reward_prior: The prior p in (0, 1) that waiting will be rewarded.
        serotonin: A 5-HT level in [0, 1], or a preset name (`low`, `high`); sets `reward_prior`.
        decision_interval_s: Clock seconds between decision instants (> 0).
        mode: `paper` draws a fresh u at every instant and quits when u > S(t) (the robot's rule);
            `survival` draws one u per target and quits once S(t) < u.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    mu_s: float = 40.0
    sigma_s: float = Field(20.0, gt=0.0)
    beta: float = Field(50.0, ge=0.0)
    reward_prior: float = Field(0.5, gt=0.0, lt=1.0)
    serotonin: float | None = Field(None, ge=0.0, le=1.0)
    decision_interval_s: float = Field(1.0, ge=MIN_DECISION_INTERVAL_S, le=MAX_DECISION_INTERVAL_S)
    mode: Literal["paper", "survival"] = "paper"

    @model_validator(mode="before")
    @classmethod
    def _serotonin_sets_prior(cls, data: object) -> object:
        if not isinstance(data, dict) or data.get("serotonin") is None:
            return data
        level = data["serotonin"]
        if isinstance(level, str):
            if level not in SEROTONIN_PRESETS:
                return data  # field validation reports the bad value
            level = SEROTONIN_PRESETS[level]
        if "reward_prior" in data:
            raise ValueError("give either `serotonin` or `reward_prior`, not both")
        if isinstance(level, int | float) and 0.0 <= level <= 1.0:
            return {**data, "serotonin": level, "reward_prior": reward_prior_for(level)}
        return data

    @classmethod
    def create(cls, **params: object) -> PatienceModel:
        """Validate parameters, raising `ConfigError` that names each bad field and its value."""
        try:
            return cls.model_validate(params)
        except ValidationError as error:
            raise ConfigError.from_validation(error, "patience") from None

    @classmethod
    def for_serotonin(cls, level: float | str, **params: object) -> PatienceModel:
        """The model at a serotonin level (a number in [0, 1] or `low`/`high`)."""
        return cls.create(serotonin=level, **params)

    def arrival_cdf(self, t_s: npt.ArrayLike) -> FloatArray:
        """F(t): probability that arrival would have happened by time t."""
        return np.exp(self._log_arrival_cdf(t_s))

    def _log_arrival_cdf(self, t_s: npt.ArrayLike) -> FloatArray:
        z = (np.asarray(t_s, dtype=float) - self.mu_s) / self.sigma_s
        return np.asarray(log_ndtr(z), dtype=float)

    def _log_posterior(self, t_s: npt.ArrayLike) -> FloatArray:
        z = (np.asarray(t_s, dtype=float) - self.mu_s) / self.sigma_s
        log_still_coming = math.log(self.reward_prior) + log_ndtr(-z)
        log_given_up = math.log1p(-self.reward_prior)
        return np.asarray(log_still_coming - np.logaddexp(log_still_coming, log_given_up))

    def posterior(self, t_s: npt.ArrayLike) -> FloatArray:
        """P(t): posterior that arrival is still coming (the "5-HT(t)" of the paper)."""
        return np.exp(self._log_posterior(t_s))

    def log_wait_chance(self, k_s: npt.ArrayLike) -> FloatArray:
        """log w(k): log of the chance to keep waiting through second k."""
        return np.asarray(-np.logaddexp(0.0, -self.beta * self.posterior(k_s)))

    def wait_chance(self, k_s: npt.ArrayLike) -> FloatArray:
        """w(k) = 1 / (1 + exp(-beta * P(k)))."""
        return np.exp(self.log_wait_chance(k_s))

    def log_survival(self, t_s: npt.ArrayLike) -> FloatArray:
        """log S(t) = sum over whole seconds k = 1..floor(t) of log w(k); log S(t <= 1) sums nothing."""
        t = np.asarray(t_s, dtype=float)
        if np.isnan(t).any():
            raise ConfigError("Expected `t_s` to be a number, actually: NaN")
        whole = np.floor(np.clip(t, 0.0, None)).astype(np.int64)
        top = int(whole.max(initial=0))
        cumulative = np.concatenate(([0.0], np.cumsum(self.log_wait_chance(np.arange(1, top + 1)))))
        return np.asarray(cumulative[whole], dtype=float)

    def survival(self, t_s: npt.ArrayLike) -> FloatArray:
        """S(t) = p(wait|t), the chance the robot is still waiting at time t; S(0) = 1."""
        return np.exp(self.log_survival(t_s))

    def quit_time_pmf(self, horizon_s: int) -> tuple[npt.NDArray[np.int64], FloatArray]:
        """Chance of quitting at each whole second k = 1..horizon_s on a waypoint never reached.

        With a fresh u at every instant and a quit when u > S(k) (`paper` mode, 1 s draws),
        P(quit at k) = prod_{j<k} S(j) * (1 - S(k)).

        Returns:
            The instants k (s) and their probabilities.
        """
        k = np.arange(1, horizon_s + 1)
        survival = self.survival(k)
        log_kept = np.concatenate(([0.0], np.cumsum(np.log(survival[:-1]))))
        return k, np.exp(log_kept) * (1.0 - survival)

    def decision(self, rng: np.random.Generator) -> PatienceDecision:
        """A fresh quit/keep-waiting decision process for one target, drawing from `rng`."""
        return PatienceDecision(self, rng)


@lru_cache(maxsize=64)
def _log_survival_table(model: PatienceModel) -> list[float]:
    """log S at whole seconds 0, 1, 2, ...; shared by every decision of one model, grown on demand."""
    return [0.0]


@dataclass(frozen=True, slots=True)
class PatienceDraw:
    """One decision instant: the time on target, the survival there, the uniform draw, the verdict.

    Args:
        t_s: Decision instant, seconds since the target was set.
        survival: S(t) at that instant.
        u: The uniform draw compared with S(t).
        quit: True when this draw said give up.
    """

    t_s: float
    survival: float
    u: float
    quit: bool


class PatienceDecision:
    """Answers "quit now?" for one target, at fixed decision instants k * interval.

    Draws happen only at the instants, never at the caller's tick times, and one call that spans
    several instants catches up with one draw per instant crossed, so the quit-time distribution
    does not depend on the tick rate. Every draw is kept in `draws` for logging.

    Args:
        model: The patience parameters.
        rng: The random stream to draw from (seeded by the caller).
    """

    def __init__(self, model: PatienceModel, rng: np.random.Generator) -> None:
        self.model = model
        self._rng = rng
        self._survival_threshold: float | None = None
        self._next_instant = 1
        self._next_due_s = model.decision_interval_s
        self._log_survival_by_second = _log_survival_table(model)
        self.draws: list[PatienceDraw] = []
        self.quit_time_s: float | None = None

    def reset(self) -> None:
        """Start over for a new target: decision instants count again from zero."""
        self._survival_threshold = None
        self._next_instant = 1
        self._next_due_s = self.model.decision_interval_s
        self.draws = []
        self.quit_time_s = None

    def survival_at(self, elapsed_s: float) -> float:
        """S(t) at a time on target, from a running log-space sum extended as time goes on."""
        whole = max(0, math.floor(elapsed_s))
        table = self._log_survival_by_second
        if whole >= len(table):
            seconds = np.arange(len(table), whole + 1)
            table.extend((table[-1] + np.cumsum(self.model.log_wait_chance(seconds))).tolist())
        return math.exp(table[whole])

    def should_quit(self, elapsed_s: float) -> bool:
        """True once a decision instant at or before `elapsed_s` has said give up (then stays True)."""
        if self.quit_time_s is not None:
            return True
        interval = self.model.decision_interval_s
        while elapsed_s >= self._next_due_s:
            t_s = self._next_due_s
            self._next_instant += 1
            self._next_due_s = self._next_instant * interval
            if self._draw(t_s).quit:
                self.quit_time_s = t_s
                return True
        return False

    def _draw(self, t_s: float) -> PatienceDraw:
        survival = self.survival_at(t_s)
        if self.model.mode == "paper":
            u = float(self._rng.random())
            quit_now = u > survival
        else:
            if self._survival_threshold is None:
                self._survival_threshold = float(self._rng.random())
            u = self._survival_threshold
            quit_now = survival < u
        draw = PatienceDraw(t_s, survival, u, quit_now)
        self.draws.append(draw)
        return draw
