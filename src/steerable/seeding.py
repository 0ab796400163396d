"""The one place randomness is seeded: torch's global generator and the numpy generator every loop draws from."""

from __future__ import annotations

import zlib

import numpy as np
from threadpoolctl import threadpool_limits


def seed_everything(seed: int, *, torch_threads: int = 1) -> np.random.Generator:
    """Seed torch (network initialisation) and return the numpy generator for everything else.

    Also fixes the thread count of torch and of numpy's BLAS: results are reproducible for a given count, and
    for networks this small one thread is the fastest on CPU (two BLAS threads measured 6% slower here, on
    twice the CPU time).
    """
    import torch  # here, not at the top: `derive_seed` serves code that steers without torch

    torch.manual_seed(seed)
    torch.set_num_threads(torch_threads)
    threadpool_limits(limits=torch_threads, user_api="blas")
    return np.random.default_rng(seed)


def derive_seed(seed: int, stream: str) -> int:
    """A seed for a named sub-stream (``"subgoal"``, a trial number...): stable across runs and machines."""
    return (seed * 1_000_003 + zlib.crc32(stream.encode())) % 2**32
