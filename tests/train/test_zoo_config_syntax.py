"""One ``policy_kwargs`` syntax for ``shimmy-env train`` and rl-zoo3 (issue #15): rl-zoo3
evals ``"dict(activation_fn=nn.ReLU, ...)"`` with ``nn = torch.nn`` in scope; shimmy parses
the same string with ast (whitelisted activations, nothing evaluated)."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from shimmy_env.resources import config_path  # noqa: E402
from shimmy_env.train.config import ACTIVATIONS, ConfigError, activation_name, algo_kwargs, validate  # noqa: E402

ZOO_FORM = "dict(activation_fn=nn.ReLU, net_arch=dict(pi=[64, 64], vf=[64, 64]), ortho_init=False, log_std_init=-0.5)"


def _raw(policy_kwargs: Any) -> dict[str, Any]:
    raw = yaml.safe_load(config_path("ppo").read_text())
    raw = copy.deepcopy(raw)
    raw["NLGShimmy-v0"]["policy_kwargs"] = policy_kwargs
    return raw


def test_rl_zoo3_form_gives_what_rl_zoo3_evaluates() -> None:
    import torch

    got = algo_kwargs(validate(_raw(ZOO_FORM)))["policy_kwargs"]
    # what rl_zoo3.exp_manager does with the same string (``from torch import nn`` in scope)
    want = eval(ZOO_FORM, {"nn": torch.nn})  # noqa: S307 - a constant of this test, the reference behaviour
    assert got == want
    assert got["activation_fn"] is torch.nn.ReLU


@pytest.mark.parametrize("form", ["dict(activation_fn=torch.nn.Tanh)", "dict(activation_fn='Tanh')",
                                  "dict(activation_fn='tanh')", "{'activation_fn': nn.Tanh}",
                                  {"activation_fn": "nn.Tanh"}])
def test_other_activation_spellings(form: Any) -> None:
    import torch

    assert algo_kwargs(validate(_raw(form)))["policy_kwargs"]["activation_fn"] is torch.nn.Tanh


@pytest.mark.parametrize("form", ["dict(activation_fn=nn.Module)", "dict(activation_fn=os.system)",
                                  "dict(activation_fn=__import__('os').system('true'))", "dict(**x)",
                                  "dict(net_arch=[64] * 2)", "dict(activation_fn='Linear')"])
def test_code_and_unknown_names_are_refused(form: str) -> None:
    with pytest.raises(ConfigError, match="policy_kwargs"):
        validate(_raw(form))


def test_activation_names() -> None:
    assert activation_name("nn.LeakyReLU") == activation_name("torch.nn.LeakyReLU") == "LeakyReLU"
    assert set(ACTIVATIONS) >= {"ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU"}
    with pytest.raises(ConfigError, match="allowed"):
        activation_name("nn.Conv2d")


def test_literal_without_activation_still_parses() -> None:
    cfg = validate(_raw("dict(net_arch=[32])"))
    assert algo_kwargs(cfg)["policy_kwargs"] == {"net_arch": [32]}
