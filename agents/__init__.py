"""Repository scripts around :mod:`shimmy_env` (not installed with the package).

* ``python -m agents.train``: training (:mod:`shimmy_env.train`);
* ``python -m agents.evaluate``: trained models next to every baseline;
* ``python -m agents.analyze_policy``: what a trained policy does;
* ``python -m agents.readme_results``: the README's results table from ``pretrained/eval``.
* ``python -m agents.realistic_ablation``: the realistic-track ablation table and figure;
* ``python -m agents.training_reward``: controllers scored by a config's own training reward;
* ``python -m agents.free_play_diagnostic``: PPO with and without the free play observed.

Run them from the checkout (``python -m`` puts the current directory on the path).
"""

from pathlib import Path

#: The repository checkout that holds these scripts (``pretrained/``, ``configs/``, ``README.md``).
REPO = Path(__file__).resolve().parent.parent

__all__ = ["REPO"]
