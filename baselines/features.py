"""A compact CNN feature extractor for small kitchens (SB3's NatureCNN needs 36x36 inputs)."""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


class SmallGridCNN(BaseFeaturesExtractor):
    """Three 3x3 convolutions (padding 1, so any grid of at least 1x1 cells works) and a
    linear layer over a ``(channels, height, width)`` grid observation.

    Inputs are divided by the observation space's upper bounds first, so counts and
    cook-time channels (ticks) come in as [0, 1] like the binary channels.
    """

    def __init__(
        self, observation_space: gymnasium.spaces.Box, features_dim: int = 64, channels: int = 25
    ) -> None:
        super().__init__(observation_space, features_dim)
        c, h, w = observation_space.shape
        high = np.asarray(observation_space.high, np.float32)
        scale = np.where(np.isfinite(high) & (high > 0), 1.0 / np.maximum(high, 1e-8), 1.0)
        self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32))
        self.cnn = nn.Sequential(
            nn.Conv2d(c, channels, 3, padding=1),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        self.linear = nn.Sequential(nn.Linear(channels * h * w, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """Features ``(batch, features_dim)`` of a batch of observations."""
        return self.linear(self.cnn(observations * self.scale))
