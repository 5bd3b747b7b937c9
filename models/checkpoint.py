"""Self-describing checkpoints: encoder and head configuration, data fingerprint, metrics, weights.

A checkpoint is a torch.save'd dict of plain types and tensors, read with torch.load(weights_only=True),
so loading never executes code from the file. Weights are stored as float16 to keep the shipped file
small and restored to float32. Every failure to read or match a file is a CheckpointError naming it.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path

import torch
from torch import nn

FORMAT = "snare_ros.grounding/1"


class CheckpointError(ValueError):
    """A checkpoint is missing, unreadable, truncated, or does not match the model it describes."""


def save_checkpoint(path: str | Path, meta: dict, modules: dict[str, nn.Module]) -> None:
    """meta: JSON-serialisable description; modules: name -> module whose weights are stored."""
    tensors = {f"{name}.{key}": value.detach().to(torch.float16) if value.is_floating_point() else value
               for name, module in modules.items() for key, value in module.state_dict().items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": FORMAT, "meta": json.dumps(meta, sort_keys=True), "tensors": tensors}, path)


def read_checkpoint(path: str | Path) -> tuple[dict, dict[str, torch.Tensor]]:
    """(meta, tensors) of a checkpoint file."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file not found")
    try:
        raw = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, OSError, pickle.UnpicklingError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{path}: not a readable checkpoint (corrupt or truncated?): {err}") from err
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        found = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise CheckpointError(f"{path}: expected checkpoint format {FORMAT!r}, found {found!r}")
    try:
        meta = json.loads(raw["meta"])
        tensors = dict(raw["tensors"])
    except (KeyError, TypeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: checkpoint metadata is unreadable: {err!r}") from err
    return meta, tensors


def load_module_weights(path: str | Path, module: nn.Module, name: str, tensors: dict[str, torch.Tensor]) -> None:
    """Fill `module` from the tensors stored under `name.`; any missing, extra or misshapen one is an error."""
    prefix = f"{name}."
    stored = {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}
    expected = module.state_dict()
    missing, extra = sorted(expected.keys() - stored.keys()), sorted(stored.keys() - expected.keys())
    if missing or extra:
        raise CheckpointError(f"{path}: weights of {name!r} do not match its configuration: "
                              f"missing {missing[:3]}, unexpected {extra[:3]}")
    for key, value in expected.items():
        if stored[key].shape != value.shape:
            raise CheckpointError(f"{path}: {name}.{key} has shape {tuple(stored[key].shape)}, "
                                  f"the configuration needs {tuple(value.shape)}")
    module.load_state_dict({k: v.to(expected[k].dtype) for k, v in stored.items()})
