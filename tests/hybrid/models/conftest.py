import pytest
import torch


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    # the models here are tiny: one intra-op thread is faster than waking a second one on
    # the shared CI machine, and timings stay out of the tests anyway
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
