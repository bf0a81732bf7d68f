"""Streaming large batches: ``finite_screw.iter_chunks`` and the memory limit."""

import numpy as np
import pytest

import finite_screw as fs
from finite_screw import robots



@pytest.fixture(scope="module")
def panda():
    try:
        return robots.load("panda")
    except FileNotFoundError:
        pytest.skip("example-robot-data is not installed")


def test_chunks_cover_the_batch_and_match_the_numpy_reference(panda):
    rng = np.random.default_rng(3)
    q = rng.uniform(-2, 2, size=(2, 13, panda.nq))
    T_ref = panda.forward_kinematics(q, backend="numpy").reshape(26, -1, 4, 4)
    starts = []
    for start, T in fs.iter_chunks(panda.forward_kinematics, q, chunk=5):
        starts.append(start)
        np.testing.assert_allclose(T, T_ref[start : start + 5], rtol=0, atol=1e-13)
    assert starts == [0, 5, 10, 15, 20, 25]


def test_chunks_pass_keywords_to_the_jacobian(panda):
    q = np.random.default_rng(4).uniform(-2, 2, size=(7, panda.nq))
    J_ref = panda.jacobian(q, "panda_hand", "local", backend="numpy")
    got = np.concatenate([J for _, J in fs.iter_chunks(panda.jacobian, q, chunk=3, frame="panda_hand",
                                                         reference="local")])
    np.testing.assert_allclose(got, J_ref, rtol=0, atol=1e-13)


def test_bad_chunk_size_names_the_argument(panda):
    with pytest.raises(fs.InvalidInputError, match="chunk"):
        list(fs.iter_chunks(panda.forward_kinematics, np.zeros((3, panda.nq)), chunk=0))


def test_a_result_over_the_memory_limit_says_how_much_it_needs(panda, monkeypatch):
    monkeypatch.setenv("FINITE_SCREW_MAX_BYTES", str(10**8))
    q = np.broadcast_to(np.zeros(panda.nq), (10**6, panda.nq))  # a view: costs nothing
    needed = 10**6 * len(panda.frame_names) * 16 * 8  # float64 4x4 per frame and configuration
    with pytest.raises(fs.InvalidInputError, match=f"needs {needed} bytes"):
        panda.forward_kinematics(q)
