"""Checkpoint files: a state dict plus its config, saved with `torch.save`, read with ``weights_only=True``.

A checkpoint is a plain dict ``{"kind": str, "config": dict, "state_dict": dict[str, Tensor]}``, so
loading it never unpickles arbitrary objects. Every way a file can be wrong (unreadable, another
kind, a config that does not validate, tensors of the wrong shapes) becomes one `ConfigError` that
names the file and the mismatch.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import Any, TypeVar

import torch
from pydantic import BaseModel, ValidationError

from bt_nav.errors import ConfigError

ConfigT = TypeVar("ConfigT", bound=BaseModel)


def save_checkpoint(path: Path, kind: str, config: BaseModel, module: torch.nn.Module) -> None:
    """Write a module's weights and the config that built it.

    Args:
        path: Destination file (parent folders are created).
        kind: What the file holds (``dqn``, ``segmenter``); checked on load.
        config: The pydantic config the module was built from.
        module: The network whose ``state_dict`` is saved.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"kind": kind, "config": config.model_dump(mode="json"), "state_dict": module.state_dict()}
    torch.save(payload, path)


def load_checkpoint(path: Path, kind: str, config_type: type[ConfigT]) -> tuple[ConfigT, dict[str, Any]]:
    """Read a checkpoint written by `save_checkpoint`.

    Args:
        path: The checkpoint file.
        kind: The kind the file must hold.
        config_type: The pydantic model its config must validate as.

    Returns:
        The validated config and the state dict.

    Raises:
        ConfigError: The file is missing, corrupted, of another kind, or its config is invalid.
    """
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ConfigError(f"checkpoint '{path}': no such file") from None
    except (RuntimeError, pickle.UnpicklingError, EOFError, zipfile.BadZipFile, OSError, ValueError) as e:
        raise ConfigError(f"checkpoint '{path}': not a readable torch checkpoint ({e})") from e
    if not isinstance(payload, dict) or not {"kind", "config", "state_dict"} <= payload.keys():
        raise ConfigError(
            f"checkpoint '{path}': expected a dict with 'kind', 'config', 'state_dict', "
            f"actually: {type(payload).__name__}"
        )
    if payload["kind"] != kind:
        raise ConfigError(f"checkpoint '{path}': expected kind '{kind}', actually: '{payload['kind']}'")
    try:
        config = config_type.model_validate(payload["config"])
    except ValidationError as e:
        raise ConfigError(f"checkpoint '{path}': invalid config: {e}") from e
    return config, dict(payload["state_dict"])


def load_weights(path: Path, module: torch.nn.Module, state_dict: dict[str, Any]) -> None:
    """Load a checkpoint's state dict into a module built from its config.

    Args:
        path: The checkpoint file (for the message).
        module: The freshly built network.
        state_dict: The tensors read from the file.

    Raises:
        ConfigError: Missing, unexpected or wrongly shaped tensors.
    """
    try:
        module.load_state_dict(state_dict, strict=True)
    except RuntimeError as e:
        detail = " ".join(str(e).split())
        raise ConfigError(f"checkpoint '{path}': weights do not match the network: {detail}") from e
