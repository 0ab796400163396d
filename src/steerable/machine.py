"""Where a measurement ran, stored with its numbers: the machine (`machine_info`) and, for a benchmark, the
versions that set its speed (`machine`)."""

from __future__ import annotations

import os
import platform
from typing import Any


def machine_info() -> dict[str, Any]:
    """Where an experiment ran: CPU count, architecture, Python version (stored with its results)."""
    return {"cpus": os.cpu_count(), "machine": platform.machine(), "python": platform.python_version()}


def machine() -> dict[str, Any]:
    """The machine a benchmark ran on, stored with its numbers: `machine_info` and the versions that set the
    speed (the processor, torch and its threads, numpy, steerable)."""
    import numpy as np
    import torch

    from steerable.version import __version__

    return {
        **machine_info(),
        "processor": platform.processor() or platform.machine(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "steerable": __version__,
        "torch_threads": torch.get_num_threads(),
    }
