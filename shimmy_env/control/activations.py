"""The ``torch.nn`` activation classes a policy may name, by name (no code is evaluated).

Training configs name them in ``policy_kwargs`` (rl-zoo3's ``"dict(activation_fn=nn.ReLU)"``,
or ``"ReLU"``), and SB3 stores them in a model zip as the text ``"<class
'torch.nn.modules.activation.ReLU'>"`` beside the pickle; both resolve through
:func:`activation_name` against the whitelist :data:`ACTIVATIONS`.  Standard library only
(:func:`activation_class` imports torch).
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["ACTIVATIONS", "activation_class", "activation_name"]

#: ``torch.nn`` activation classes accepted by name.
ACTIVATIONS = ("CELU", "ELU", "GELU", "Hardswish", "Hardtanh", "Identity", "LeakyReLU", "Mish", "ReLU", "ReLU6",
               "SELU", "SiLU", "Sigmoid", "Softplus", "Softsign", "Tanh", "Tanhshrink")
_BY_LOWER = {a.lower(): a for a in ACTIVATIONS}
_CLASS_TEXT = re.compile(r"^<class '([A-Za-z_][\w.]*)'>$")


def activation_name(value: Any) -> str:
    """The canonical class name of an activation given as ``"nn.ReLU"``, ``"torch.nn.ReLU"``,
    ``"ReLU"``, ``"relu"``, SB3's text ``"<class 'torch.nn.modules.activation.ReLU'>"`` or the
    class itself.

    Raises
    ------
    ValueError
        Not one of :data:`ACTIVATIONS` (the message lists them).
    """
    text = str(getattr(value, "__name__", value)).strip()
    m = _CLASS_TEXT.match(text)
    if m:
        module, _, text = m.group(1).rpartition(".")
        if not (module == "torch.nn" or module.startswith("torch.nn.")):
            text = ""
    for prefix in ("torch.nn.", "nn."):
        text = text.removeprefix(prefix)
    name = _BY_LOWER.get(text.lower())
    if name is None:
        raise ValueError(f"{value!r} is not a torch.nn activation; allowed: {', '.join(ACTIVATIONS)}")
    return name


def activation_class(value: Any) -> type:
    """The ``torch.nn`` class of :func:`activation_name` ``(value)`` (imports torch)."""
    import torch

    cls: type = getattr(torch.nn, activation_name(value))
    return cls
