import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from hybrid.engine import distributed as D
from hybrid.engine.checkpoint import load_checkpoint
from hybrid.errors import InputError

WORKER = Path(__file__).parent / "ddp_worker.py"


@pytest.mark.slow
@pytest.mark.parametrize("sampling", ["room", "two_scale"])
def test_two_gloo_processes_stay_identical(tmp_path, sampling):
    # two_scale: column batches leave the scene head without gradients (DDP must allow it)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "TQDM_DISABLE": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
           str(WORKER), str(tmp_path), sampling]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    ranks = [torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in (0, 1)]
    assert [r["world"] for r in ranks] == [2, 2] and ranks[0]["epochs"] == 1
    a, b = ranks[0]["state"], ranks[1]["state"]
    assert a.keys() == b.keys()
    for key in a:  # parameters and BatchNorm buffers
        assert torch.equal(a[key], b[key]), key
    last = load_checkpoint(tmp_path / "run" / "last.pt")
    assert len(last.rng_state) == 2  # one random state per rank, for exact resumption
    for key in a:
        assert torch.equal(last.model_state[key], a[key])


def test_single_process_context(monkeypatch):
    monkeypatch.delenv("WORLD_SIZE", raising=False)
    ctx = D.init_distributed("cpu")
    assert ctx == D.DistContext() and ctx.is_main and not ctx.distributed
    t = torch.ones(3)
    assert D.all_reduce_sum(t, ctx) is t and torch.equal(t, torch.ones(3))
    assert D.all_gather_object({"a": 1}, ctx) == [{"a": 1}]
    model = torch.nn.Linear(2, 2)
    assert D.wrap_model(model, ctx) is model
    D.sync_buffers(model, ctx), D.barrier(ctx), D.cleanup(ctx)  # no-ops


def test_resolve_device(monkeypatch):
    assert D.resolve_device("cpu") == torch.device("cpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert D.resolve_device("auto") == torch.device("cpu")
    assert D.resolve_device(None) == torch.device("cpu")
    with pytest.raises(InputError, match="device 'cuda' requested but CUDA is not available"):
        D.resolve_device("cuda")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert D.resolve_device("auto", local_rank=1) == torch.device("cuda:1")
    assert D.resolve_device("cuda", local_rank=1) == torch.device("cuda:1")
    assert D.resolve_device("cuda:0", local_rank=1) == torch.device("cuda:0")
