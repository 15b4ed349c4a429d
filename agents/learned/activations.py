"""The activation functions a config may name, once: config name -> (torch.nn class, numpy);
flax (`agents.training.backends`) names them as the configs do."""

from __future__ import annotations

import numpy as np

ACTIVATIONS = {
    "tanh": ("Tanh", np.tanh),
    "relu": ("ReLU", lambda x: np.maximum(x, 0.0)),
    "elu": ("ELU", lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))),
    "leaky_relu": ("LeakyReLU", lambda x: np.where(x > 0, x, 0.01 * x)),
    "silu": ("SiLU", lambda x: x / (1.0 + np.exp(-x))),
}

