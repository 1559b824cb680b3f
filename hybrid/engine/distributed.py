"""Data-parallel training with PyTorch DDP, launched by ``torchrun``.

``torchrun --nproc_per_node=K -m hybrid.cli.main train ...`` (or
``torchrun --nnodes=M --node_rank=R --master_addr=HOST ...`` across machines) starts one
process per device and sets ``RANK``, ``WORLD_SIZE``, ``LOCAL_RANK``, ``MASTER_ADDR`` and
``MASTER_PORT``; :func:`init_distributed` reads them and joins the process group with
the ``nccl`` backend on CUDA and ``gloo`` on CPU. Without those variables everything runs
in one process and the collective helpers below do nothing, so the trainer has one code
path.

Every rank holds the whole data set in memory; :class:`torch.utils.data.DistributedSampler`
gives each rank its share of the training samples, validation samples are split by
stride and their confusion matrices summed. DDP averages gradients, so the parameters
stay identical; BatchNorm running statistics are copied from rank 0 at every forward
by DDP and once more by :func:`sync_buffers` before validation and saving.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist

from hybrid.errors import InputError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class DistContext:
    """Where this process stands.

    Attributes
    ----------
    rank, world_size, local_rank : int
        0, 1, 0 when not launched by torchrun.
    device : torch.device
    distributed : bool
        True when a process group was initialised.
    """

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")
    distributed: bool = False

    @property
    def is_main(self) -> bool:
        """True on rank 0, the process that logs and writes files."""
        return self.rank == 0


def resolve_device(device: str | torch.device | None = "auto", local_rank: int = 0) -> torch.device:
    """``"auto"``/None: ``cuda:<local_rank>`` when CUDA is available, else CPU.

    Raises
    ------
    InputError
        When ``device`` names no torch device, or CUDA is asked for and not available.
    """
    if device is None or device == "auto":
        return torch.device(f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(device)
    except (RuntimeError, TypeError):
        raise InputError(f"device {device!r} is not a torch device; use cpu, cuda, cuda:K "
                         "or auto") from None
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise InputError(f"device {str(device)!r} requested but CUDA is not available; "
                             "use device=cpu or device=auto")
        if device.index is None:
            device = torch.device(f"cuda:{local_rank}")
    return device


def init_distributed(device: str | torch.device | None = "auto") -> DistContext:
    """Join the torchrun process group when launched by torchrun, else run alone.

    Parameters
    ----------
    device : str or torch.device, default="auto"
        See :func:`resolve_device`; under torchrun a CUDA device gets the local rank as
        its index.

    Returns
    -------
    DistContext
    """
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    if world_size <= 1 or "RANK" not in os.environ:
        return DistContext(device=resolve_device(device))
    rank = int(os.environ["RANK"])
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    dev = resolve_device(device, local_rank)
    backend = "nccl" if dev.type == "cuda" else "gloo"
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    if not dist.is_initialized():
        dist.init_process_group(backend=backend, rank=rank, world_size=world_size)
    logger.info("rank %d/%d on %s (%s)", rank, world_size, dev, backend)
    return DistContext(rank=rank, world_size=world_size, local_rank=local_rank, device=dev,
                       distributed=True)


def cleanup(ctx: DistContext) -> None:
    """Leave the process group (no-op when not distributed)."""
    if ctx.distributed and dist.is_initialized():
        dist.destroy_process_group()


def wrap_model(model: torch.nn.Module, ctx: DistContext, *,
               find_unused_parameters: bool = False) -> torch.nn.Module:
    """The model wrapped in ``DistributedDataParallel`` when distributed, else itself.

    ``find_unused_parameters``: some steps leave parameters without a gradient (two-scale
    training: a column batch's loss does not reach the scene head).
    """
    if not ctx.distributed:
        return model
    ids = [ctx.device.index] if ctx.device.type == "cuda" else None
    return torch.nn.parallel.DistributedDataParallel(
        model, device_ids=ids, find_unused_parameters=find_unused_parameters)


def all_reduce_sum(tensor: torch.Tensor, ctx: DistContext) -> torch.Tensor:
    """Sum ``tensor`` over ranks, in place (unchanged when not distributed)."""
    if ctx.distributed:
        dist.all_reduce(tensor, op=dist.ReduceOp.SUM)
    return tensor


def all_gather_object(obj: Any, ctx: DistContext) -> list:
    """``[obj of rank 0, obj of rank 1, ...]`` on every rank (``[obj]`` when alone)."""
    if not ctx.distributed:
        return [obj]
    out: list = [None] * ctx.world_size
    dist.all_gather_object(out, obj)
    return out


def sync_buffers(model: torch.nn.Module, ctx: DistContext) -> None:
    """Copy rank 0's buffers (BatchNorm running statistics) to every rank."""
    if ctx.distributed:
        for buffer in model.buffers():
            dist.broadcast(buffer, src=0)


def barrier(ctx: DistContext) -> None:
    """Wait for every rank (no-op when not distributed)."""
    if ctx.distributed:
        dist.barrier()
