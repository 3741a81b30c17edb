"""Load OpenRDW's SRL networks (ONNX) with onnxruntime: the ``srl`` extra.

The networks are never copied into the project: the user gives the folder that
holds ``SRLNet_{10,20,30,40,50}.onnx`` (``--srl-models PATH`` or the
``FREEWALK_SRL_MODELS`` environment variable; the benchmark uses
``../shared/data/rdw/openrdw-srlnet``).  ``load_srl_policy`` returns the policy
callable redirect/srl.py runs: input ``input`` (1 x 30 float32), output ``24``
(the action mean).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.errors import ConfigError, require
from freewalk.redirect.srl import Policy

ENV = "FREEWALK_SRL_MODELS"


def srl_models_dir(path: str | Path | None) -> Path:
    """The folder given, else $FREEWALK_SRL_MODELS; ConfigError naming both when neither."""
    text = str(path) if path is not None else os.environ.get(ENV)
    if not text:
        raise ConfigError(
            "controller 'srl' needs OpenRDW's SRL networks: give the folder holding "
            f"SRLNet_10.onnx ... SRLNet_50.onnx with --srl-models PATH or ${ENV} "
            "(and pip install 'freewalk[srl]')"
        )
    return Path(text)


def load_srl_policy(models_dir: str | Path | None, width_m: int) -> Policy:
    """The network for a room width (10-50 m) as a callable; clear errors when missing.

    Sessions are kept per (folder, width) for the life of the process."""
    folder = srl_models_dir(models_dir)
    return _load(str(folder.resolve()), int(width_m))


@functools.lru_cache(maxsize=8)
def _load(folder_text: str, width_m: int) -> Policy:
    folder = Path(folder_text)
    f = folder / f"SRLNet_{width_m}.onnx"
    if not f.is_file():
        raise ConfigError(
            f"controller 'srl': no network {f.name} in {folder} (give the folder of "
            "OpenRDW's SRLNet_*.onnx with --srl-models PATH)"
        )
    ort: Any = require("onnxruntime", "srl")
    try:
        session = ort.InferenceSession(str(f), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own types for a bad file
        raise ConfigError(f"controller 'srl': cannot load {f}: {exc}") from exc

    def policy(x: np.ndarray) -> np.ndarray:
        out = session.run(["24"], {"input": np.asarray(x, dtype=np.float32).reshape(1, -1)})
        return np.asarray(out[0], dtype=float).reshape(-1)

    return policy
