"""A motion critic for training the proposed network adversarially (`train --adversarial-weight`).

The network of Fig. 4 is deterministic and trained toward the truth's poses. Where the words do
not say which hand a speaker uses, how large a gesture is or on which word a beat falls, the MSE
is lowest for the average of the possibilities, and the average of several gestures is a motion
no person makes (the FGD says so: 5.06 for the 32-epoch checkpoint, 0.25 for random stretches of
people's motion). A critic that learns to tell people's motion windows from the network's, and a
loss term that rewards the network for fooling it, prefer committing to one of the possibilities
(least-squares GAN, Mao et al. 2017; adversarial training of a speech-to-gesture network as in
Yoon et al. 2020). The critic is a training aid only: it is kept in the training state for
`--resume`, never in the checkpoint, and the network is unchanged.

It judges motion alone (unconditional): a window of 30 frames (the seed and the generated poses)
in joint coordinates, with each frame's step beside it, through three strided 1D convolutions;
its score is the mean of its per-stretch scores (a "patch" critic: a short stretch of motion is
judged, as people watching a clip do). The words' content is the MSE's job.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


class MotionCritic(nn.Module):
    """Scores (B,) for motion windows (B, T, C) of joint coordinates: near 1 for people's, 0 for generated."""

    def __init__(self, channels: int = 16, width: int = 64, spectral: bool = False):
        super().__init__()
        # spectral: each layer's largest singular value held at 1 (one power iteration a step), which
        # bounds how sharply the critic can turn and so how hard it can push the network
        norm = nn.utils.parametrizations.spectral_norm if spectral else (lambda layer: layer)
        self.net = nn.Sequential(
            norm(nn.Conv1d(2 * channels, width, 3, padding=1)), nn.LeakyReLU(0.2),
            norm(nn.Conv1d(width, width, 4, stride=2, padding=1)), nn.LeakyReLU(0.2),
            norm(nn.Conv1d(width, width, 4, stride=2, padding=1)), nn.LeakyReLU(0.2),
            norm(nn.Conv1d(width, 1, 3, padding=1)),
        )

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        steps = torch.cat([torch.zeros_like(windows[:, :1]), windows[:, 1:] - windows[:, :-1]], dim=1)
        # steps are about a tenth of the poses' spread: scaled up so both inputs matter from the start
        x = torch.cat([windows, 10.0 * steps], dim=-1).transpose(1, 2)
        return self.net(x).mean(dim=(1, 2))


def generator_term(critic: nn.Module, fake: torch.Tensor) -> torch.Tensor:
    """The network's adversarial loss: how far the critic's scores of its windows are from "people's" (1).

    The gradient reaches the network only: the critic's weights are frozen meanwhile (no gradient
    is kept for them, and under DistributedDataParallel none is reduced outside the critic's step)."""
    parameters = list(critic.parameters())
    for parameter in parameters:
        parameter.requires_grad_(False)
    try:
        return torch.mean((critic(fake) - 1.0) ** 2)
    finally:
        for parameter in parameters:
            parameter.requires_grad_(True)


def critic_loss(critic: nn.Module, real: torch.Tensor, fake: torch.Tensor) -> torch.Tensor:
    """The critic's least-squares loss: people's windows toward 1, the network's (detached) toward 0
    (one forward pass for both, as DistributedDataParallel wants)."""
    real_scores, fake_scores = critic(torch.cat([real, fake.detach()])).split([len(real), len(fake)])
    return torch.mean((real_scores - 1.0) ** 2) + torch.mean(fake_scores**2)


@dataclass
class Critic:
    """The motion critic and its optimizer, when the `train.TrainConfig`'s `adversarial_weight` > 0
    (`processes`: `processes.Processes`); `net` is `module` itself, or wrapped for DistributedDataParallel."""

    module: torch.nn.Module
    net: torch.nn.Module
    optimizer: torch.optim.Optimizer

    @classmethod
    def make(cls, config, channels: int, processes) -> "Critic | None":
        if config.adversarial_weight <= 0:
            return None
        torch.manual_seed(config.seed + 7919)  # its own seed: the network's initial weights stay as without it
        module = MotionCritic(channels, spectral=config.critic_norm == "spectral").to(processes.device)
        net = processes.wrap(module)
        optimizer = torch.optim.Adam(module.parameters(), lr=config.critic_lr, betas=(0.5, 0.999))
        return cls(module, net, optimizer)

    def state(self) -> dict:
        return {"critic": self.module.state_dict(), "critic_optimizer": self.optimizer.state_dict()}
