"""A run's files read without torch: a network's weights as numpy arrays, and every way the file can be bad."""

import numpy as np
import pytest
from safetensors.numpy import save_file

from steerable.errors import InputError
from steerable.methods.run_files import RUN_FORMAT, read_weights


def write(path, tensors, network="subgoal", fmt=RUN_FORMAT):
    save_file(tensors, str(path), metadata={"format": fmt, "version": "1", "network": network})
    return path


def test_weights_come_back_as_written(tmp_path):
    tensors = {"a.weight": np.arange(6, dtype=np.float32).reshape(2, 3), "a.bias": np.ones(2, dtype=np.float32)}
    weights = read_weights(write(tmp_path / "w.safetensors", tensors), "subgoal", {"a.weight": (2, 3), "a.bias": (2,)})
    assert set(weights) == set(tensors)
    assert all(np.array_equal(weights[k], tensors[k]) for k in tensors)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p, "missing checkpoint"),
        (lambda p: (p.write_bytes(b"\x08\x00\x00\x00not json"), p)[1], "corrupt checkpoint"),
        (lambda p: write(p, {"x": np.zeros(1, np.float32)}, network="policy"), "not a steerable subgoal"),
        (lambda p: write(p, {"x": np.zeros(1, np.float32)}, fmt="other"), "not a steerable subgoal"),
        (lambda p: write(p, {"x": np.zeros(3, np.float32)}), "does not fit"),
    ],
)
def test_a_bad_file_is_one_input_error_naming_it(tmp_path, make, message):
    path = make(tmp_path / "w.safetensors")
    with pytest.raises(InputError, match=message) as err:
        read_weights(path, "subgoal", {"x": (1,)})
    assert str(path) in str(err.value)
