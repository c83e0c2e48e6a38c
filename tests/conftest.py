import os

import pytest

# Keep the 2-core machine responsive while tests run in parallel with other work.
os.environ.setdefault("OMP_NUM_THREADS", "2")


@pytest.fixture
def synthetic_root(tmp_path):
    """A small real-format dataset of 2 episodes (2 s, two 48x64 cameras)."""
    from dabi_exp.source.synthetic import write_synthetic_dataset

    return write_synthetic_dataset(tmp_path / "rec", n_episodes=2, duration=2.0, image_shape=(48, 64))


@pytest.fixture(scope="session", autouse=True)
def _one_torch_thread_for_shared_fixtures():
    # Module- and session-scoped fixtures are set up before the per-test pin below, so without this
    # they ran with torch's default (the machine's cores) while the test body ran with one thread:
    # an in-process evaluation made in a module fixture then differed in the last float bit from
    # the same evaluation in the test (test_hil's served trials).
    import torch

    torch.set_num_threads(1)
    yield


@pytest.fixture(autouse=True)
def _one_torch_thread():
    # Test models are tiny: intra-op threads only add synchronisation, and on a shared 2-core box
    # (another process busy) 2 spinning OpenMP threads made one training test ~50x slower.
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
