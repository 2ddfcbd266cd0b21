"""What behaviour configs share: the strict base model, the mission constants, and their field types.

Each behaviour's parameters are one `BehaviourConfig` subclass in the behaviour's own module; its
constructor takes that model whole, and the mission registry, its defaults and the JSON Schema are
generated from it. Values that several behaviours share (the arrival radius, the oldest trusted fix)
are stated here once, as annotated field types with their bounds and descriptions.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from bt_nav.errors import ConfigError

ARRIVAL_RADIUS_M = 20.0
"""A fix this close to the target (geodesic) counts as arrival (docs/design.md#mission-rules)."""
MAX_FIX_AGE_S = 3.0
"""Oldest GPS fix, in clock seconds, still trusted for steering."""
PACKAGE_DIR = Path(str(resources.files("bt_nav")))
"""The installed ``bt_nav`` package folder: relative model paths in a config are read from here."""

ArrivalRadius = Annotated[float, Field(gt=0.0, description="A fix this close counts as arrival, m.")]
MaxFixAge = Annotated[float, Field(gt=0.0, description="Oldest GPS fix still trusted, s.")]
PositiveSeconds = Annotated[float, Field(gt=0.0)]
NonNegativeSeconds = Annotated[float, Field(ge=0.0)]
Throttle = Literal["slow", "fast"]
"""A named throttle pulse of the `PulseMap`."""


class BehaviourConfig(BaseModel):
    """Base of every behaviour's parameters: strict, frozen, no unknown keys, no inf or NaN."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


C = TypeVar("C", bound=BehaviourConfig)


def configure(model: type[C], config: C | None, overrides: Mapping[str, object], owner: str) -> C:
    """The config a behaviour's constructor takes whole, with keyword overrides checked by the same model.

    Args:
        model: The behaviour's config model.
        config: The config given (None: the model's defaults).
        overrides: Fields given as keyword arguments, applied over `config`.
        owner: The behaviour's name, for messages.

    Raises:
        ConfigError: An override is unknown or invalid; the message names each field.
    """
    if config is not None and not overrides:
        return config
    given = {} if config is None else {key: getattr(config, key) for key in config.model_fields_set}
    values = {**given, **overrides}
    try:
        return model.model_validate(values)
    except ValidationError as error:
        problems = "; ".join(
            f"`{'.'.join(str(part) for part in item['loc'])}`: {item['msg']}, actually: {item.get('input')!r}"
            for item in error.errors(include_url=False)
        )
        raise ConfigError(f"behaviour '{owner}' ({model.__name__}): {problems}") from None


def package_path(path: str) -> Path:
    """A path as written in a config: absolute as given, relative to the ``bt_nav`` package."""
    given = Path(path)
    return given if given.is_absolute() else PACKAGE_DIR / given
