"""Training on several processes: ``torchrun --nproc-per-node N -m mocapfill.cli.main train ...``.

torchrun starts N copies of the command and tells each its place (``RANK``, ``WORLD_SIZE``,
``LOCAL_RANK`` and the rendezvous address in the environment); :func:`start` joins them into
one process group (gloo on CPUs, NCCL where each process has a GPU), and the trainer wraps its
network in DistributedDataParallel: each process trains on its share of every epoch's batches
and the gradients are averaged, so N processes make one model. Without torchrun's variables
it is one process, as before.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Group:
    """This process's place among the training processes (rank 0 of 1 when alone).

    Examples
    --------
    >>> alone = Group()
    >>> alone.is_main, alone.sum(1.0, 2.0), alone.gather(3.0)
    (True, [1.0, 2.0], [3.0])
    """

    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        """The process that logs, checkpoints and writes the model."""
        return self.rank == 0

    def sum(self, *values: float) -> list[float]:
        """Each value summed over the processes (as is, alone)."""
        if self.world == 1:
            return list(values)
        t = torch.tensor(values, dtype=torch.float64)
        dist.all_reduce(t)
        return t.tolist()

    def gather(self, value: float) -> list[float]:
        """The value of every process, by rank."""
        if self.world == 1:
            return [value]
        t = torch.zeros(self.world, dtype=torch.float64)
        t[self.rank] = value
        dist.all_reduce(t)
        return t.tolist()

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()


def launched() -> bool:
    """Whether this process was started by torchrun (or another launcher setting its variables).

    Examples
    --------
    >>> import os
    >>> launched() == ("RANK" in os.environ and "WORLD_SIZE" in os.environ)
    True
    """
    return "RANK" in os.environ and "WORLD_SIZE" in os.environ


def start(device: str | None = None) -> tuple[Group, str]:
    """Join the process group if launched by torchrun; (the group, the device this process
    trains on: its own GPU under NCCL, else ``device`` or the default).

    Examples
    --------
    >>> group, device = start("cpu")  # without torchrun: one process
    >>> group, device
    (Group(rank=0, world=1, local_rank=0), 'cpu')
    """
    if not launched() or int(os.environ["WORLD_SIZE"]) <= 1:
        return Group(), device or ("cuda" if torch.cuda.is_available() else "cpu")
    local_rank = int(os.environ.get("LOCAL_RANK", 0))
    wants_cuda = (device or ("cuda" if torch.cuda.is_available() else "cpu")).startswith("cuda")
    if wants_cuda:
        torch.cuda.set_device(local_rank)
        device = f"cuda:{local_rank}"
    else:
        device = "cpu"
    if not dist.is_initialized():
        # NCCL for the gradients on GPUs; gloo for the few sums of figures kept on the CPU
        dist.init_process_group("cpu:gloo,cuda:nccl" if wants_cuda else "gloo")
    return Group(dist.get_rank(), dist.get_world_size(), local_rank), device


def stop() -> None:
    """Leave the process group, if this process joined one (nothing to do otherwise).

    Examples
    --------
    >>> stop()  # not in a process group: nothing happens
    >>> dist.is_initialized()
    False
    """
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()
