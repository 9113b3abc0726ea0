"""Where training runs: the device, and under `torchrun` this process's place among the training
processes (DistributedDataParallel: NCCL on GPUs, Gloo on CPUs)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch


def pick_device(name: str) -> torch.device:
    """The device `TrainConfig.device` names (checked by `TrainConfig.check`)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


@dataclass
class Processes:
    """This process's place among the training processes (one, or several under torchrun)."""

    rank: int = 0
    world: int = 1
    device: torch.device = torch.device("cpu")

    @property
    def main(self) -> bool:
        return self.rank == 0

    def wrap(self, module: torch.nn.Module) -> torch.nn.Module:
        """`module` itself, or wrapped for DistributedDataParallel under torchrun."""
        if self.world <= 1:
            return module
        from torch.nn.parallel import DistributedDataParallel

        return DistributedDataParallel(module, device_ids=[self.device.index] if self.device.type == "cuda" else None)


def start_processes(device_name: str) -> Processes:
    """The device, and under torchrun the process group (NCCL on GPUs, Gloo on CPUs)."""
    device = pick_device(device_name)
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return Processes(0, 1, device)
    import torch.distributed as dist

    rank, local_rank = int(os.environ["RANK"]), int(os.environ.get("LOCAL_RANK", "0"))
    if device.type == "cuda":
        device = torch.device("cuda", local_rank)
        torch.cuda.set_device(device)
    dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return Processes(rank, world, device)
