"""The machine a benchmark ran on: the keys `steerable.bench.tables` and the scripts' tables read."""

import numpy as np
import torch

from steerable import __version__
from steerable.machine import machine, machine_info


def test_machine_holds_machine_info_and_the_versions():
    got = machine()
    assert machine_info().items() <= got.items()
    assert got["steerable"] == __version__ and got["torch"] == torch.__version__ and got["numpy"] == np.__version__
    assert got["torch_threads"] == torch.get_num_threads() and got["processor"]
