"""shimmy_env: nose-wheel landing-gear shimmy with torsional free play.

* :mod:`shimmy_env.physics` - the 3-DOF model, Newmark-beta integrator, stability analysis.
* ``gymnasium.make("NLGShimmy-v0")`` - the semi-active shimmy-damper environment
  (registered on import of this package, or as ``"shimmy_env:NLGShimmy-v0"``), and its
  realistic-track variant ``gymnasium.make("NLGShimmyRealistic-v0")`` (damper lag, sensors,
  runway excitation; :mod:`shimmy_env.envs.realistic`).
"""

from __future__ import annotations

__version__ = "0.2.0"

ENV_ID = "NLGShimmy-v0"
#: The realistic-track env (damper lag, sensors, runway excitation): ``shimmy_env.envs.realistic``.
REALISTIC_ENV_ID = "NLGShimmyRealistic-v0"


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # the physics works without gymnasium
        return
    if ENV_ID not in registry:
        register(
            id=ENV_ID,
            entry_point="shimmy_env.envs.nlg_env:NLGShimmyEnv",
            vector_entry_point="shimmy_env.envs.vector:NLGShimmyVectorEnv",
            max_episode_steps=1000,
        )
    if REALISTIC_ENV_ID not in registry:  # the same core over an EnvConfig preset (shimmy_env.envs.realistic)
        register(
            id=REALISTIC_ENV_ID,
            entry_point="shimmy_env.envs.realistic:NLGShimmyRealisticEnv",
            vector_entry_point="shimmy_env.envs.realistic:NLGShimmyRealisticVectorEnv",
            max_episode_steps=1000,
        )


_register()

__all__ = ["ENV_ID", "REALISTIC_ENV_ID", "__version__"]
