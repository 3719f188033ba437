"""The results tables of ``README.md`` and the docs' results pages, generated from the results
data under ``docs/results/`` (repository only, not installed with the package).

* :mod:`studies.results.v0`: the ``NLGShimmy-v0`` tables (``docs/results/v0/summary.json``);
* :mod:`studies.results.realistic`: the ``NLGShimmyRealistic-v0`` tables and front
  (``docs/results/realistic/summary.csv``, ``variants.csv``);
* :mod:`studies.results.blocks`: every generated block of the README and the docs pages;
  ``python -m studies.results.blocks`` rewrites them in place (``make docs`` runs it; the text
  is a function of the data, so an unchanged checkout stays unchanged), ``--check`` only
  compares (a test does the same).
"""
