"""The residual-policy study on the realistic track (README.md): ``python -m studies.residual_policy``."""
