"""Checkpoint files: a state dict plus its config, saved with `torch.save`, read with ``weights_only=True``.

A checkpoint is a plain dict ``{"kind": str, "config": dict, "state_dict": dict[str, Tensor]}``, so
loading it never unpickles arbitrary objects. Every way a file can be wrong (unreadable, not a
torch archive, another kind, a config that does not validate, tensors of the wrong shapes) becomes
one `ConfigError` of one line that names the file and the mismatch. `checkpoint_problem` checks a
file's shape without importing torch (mission validation); `validate_checkpoint` loads it fully.
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from pydantic import BaseModel, ValidationError

from bt_nav.errors import ConfigError

if TYPE_CHECKING:
    import torch

ConfigT = TypeVar("ConfigT", bound=BaseModel)


def save_checkpoint(
    path: Path,
    kind: str,
    config: BaseModel,
    module: torch.nn.Module,
    extra: Mapping[str, torch.Tensor] | None = None,
) -> None:
    """Write a module's weights and the config that built it.

    Args:
        path: Destination file (parent folders are created).
        kind: What the file holds (``dqn``, ``segmenter``); checked on load.
        config: The pydantic config the module was built from.
        module: The network whose ``state_dict`` is saved.
        extra: Further tensors saved beside the weights (the loader pops them before loading).
    """
    import torch

    path.parent.mkdir(parents=True, exist_ok=True)
    state_dict = {**module.state_dict(), **(extra or {})}
    payload = {"kind": kind, "config": config.model_dump(mode="json"), "state_dict": state_dict}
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
    payload = _read(path)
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
        raise ConfigError(f"checkpoint '{path}': invalid config: {_first_line(e)}") from None
    return config, dict(payload["state_dict"])


def checkpoint_problem(path: Path) -> str | None:
    """Why a file cannot be a checkpoint (missing, not a torch.save archive), or None; torch not needed."""
    if not path.is_file():
        return f"checkpoint '{path}': no such file"
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
    except (zipfile.BadZipFile, OSError):
        return f"checkpoint '{path}': not a readable torch checkpoint (not an archive written by torch.save)"
    if not any(name.endswith("/data.pkl") for name in names):
        return f"checkpoint '{path}': not a readable torch checkpoint (the archive holds no data.pkl)"
    return None


def validate_checkpoint(path: Path) -> str:
    """Load a checkpoint into the network of its kind, as a run would; returns the kind.

    Raises:
        ConfigError: Any way the file is wrong, in one line.
    """
    payload = _read(path)
    kind = payload.get("kind") if isinstance(payload, dict) else None
    if kind not in LOADERS:
        known = ", ".join(f"'{name}'" for name in LOADERS)
        raise ConfigError(f"checkpoint '{path}': unknown kind {kind!r}; known: {known}")
    LOADERS[kind](path)
    return str(kind)


def _load_dqn(path: Path) -> None:
    from bt_nav.policies.dqn import DQNAgent

    DQNAgent.load(path)


def _load_segmenter(path: Path) -> None:
    from bt_nav.policies.segmentation import load_segmenter

    load_segmenter(path)


LOADERS: dict[str, Callable[[Path], None]] = {"dqn": _load_dqn, "segmenter": _load_segmenter}
"""What builds the network of each checkpoint kind from a file (raising `ConfigError` when it cannot)."""


def _read(path: Path) -> Any:
    import torch

    problem = checkpoint_problem(path)
    if problem is not None:
        raise ConfigError(problem)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch's weights-only unpickler raises anything (KeyError, ...) on a bad file
        raise ConfigError(
            f"checkpoint '{path}': not a readable torch checkpoint ({_first_line(e)})"
        ) from None


def _first_line(error: BaseException) -> str:
    """An exception as one short line (torch and pydantic messages run over many)."""
    lines = str(error).strip().splitlines()
    text = f"{type(error).__name__}: {lines[0] if lines else ''}"
    return text if len(text) <= 160 else text[:157] + "..."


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
        detail = detail if len(detail) <= 300 else detail[:297] + "..."
        raise ConfigError(f"checkpoint '{path}': weights do not match the network: {detail}") from None
