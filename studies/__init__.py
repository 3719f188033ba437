"""The studies of the repository (not installed with the package): one package per study
folder (``python -m studies.<folder>``), each with its README, configs and results;
``studies/README.md`` is the index.  :mod:`studies.common` holds the shared helpers and
:mod:`studies.results` generates the README's and the docs' results tables.
"""
