"""The machine a benchmark ran on, stored with its numbers: `machine_info` and the versions that set the speed."""

from __future__ import annotations

import platform
from typing import Any

import numpy as np
import torch

from steerable.experiments.parallel import machine_info
from steerable.version import __version__


def machine() -> dict[str, Any]:
    return {
        **machine_info(),
        "processor": platform.processor() or platform.machine(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "steerable": __version__,
        "torch_threads": torch.get_num_threads(),
    }
