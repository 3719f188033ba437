"""Repository scripts around :mod:`shimmy_env` (not installed with the package), thin over
:mod:`shimmy_env.train` and :mod:`shimmy_env.evaluation`:

* ``python -m agents.train``: training (the command line of :mod:`shimmy_env.train`);
* ``python -m agents.evaluate``: trained models next to every baseline;
* ``python -m agents.analyze_policy``: what a trained policy does.

The studies (scripts, configs and results of each experiment) are in ``studies/``.
Run these from the checkout (``python -m`` puts the current directory on the path).
"""
