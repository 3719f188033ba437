"""Files shipped inside the package: default training configs and trained policies.

Both are addressable by name, so the same command works from a checkout and from a pip
install (``shimmy-env train --config ppo``, ``shimmy-env evaluate --controllers
ppo_default``), and by path for a user's own files.

* configs: ``shimmy_env/configs/<name>.yaml`` (:data:`CONFIG_NAMES`);
* policies: ``shimmy_env/policies/<name>/`` with ``model.zip`` and its ``model_card.json``
  (:data:`POLICY_NAMES`: the sub-folders that hold a ``model.zip``; ``shimmy_env.policies``
  is also a package, whose ``load_sb3`` hands a policy to plain Stable-Baselines3).

Standard library only.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["CONFIG_NAMES", "POLICY_NAMES", "config_dir", "config_path", "is_name", "policy_dir", "policy_path"]


def _root() -> Path:
    return Path(str(resources.files("shimmy_env")))


def config_dir() -> Path:
    """Folder of the packaged training configs."""
    return _root() / "configs"


def policy_dir() -> Path:
    """Folder of the packaged trained policies (one sub-folder each)."""
    return _root() / "policies"


def _config_names() -> tuple[str, ...]:
    d = config_dir()
    return tuple(sorted(p.stem for p in d.glob("*.yaml"))) if d.is_dir() else ()


def _policy_names() -> tuple[str, ...]:
    d = policy_dir()
    return tuple(sorted(p.name for p in d.iterdir() if (p / "model.zip").is_file())) if d.is_dir() else ()


#: Names of the packaged training configs (``"ppo"``, ``"sac"``, ``"td3"``).
CONFIG_NAMES = _config_names()
#: Names of the packaged policies (``"ppo_default"``).
POLICY_NAMES = _policy_names()


def is_name(text: str) -> bool:
    """``text`` is a bare name (no path separator, no file suffix), not a path."""
    return "/" not in text and "\\" not in text and Path(text).suffix == "" and text not in ("", ".", "..")


def config_path(name_or_path: str | Path) -> Path:
    """The YAML file of a packaged config name (``"ppo"``) or of a path to an existing file.

    Raises
    ------
    FileNotFoundError
        Neither a packaged name nor an existing file; the message lists the names.
    """
    s = str(name_or_path)
    if is_name(s) and s in CONFIG_NAMES:
        return config_dir() / f"{s}.yaml"
    p = Path(s).expanduser()
    if p.is_file():
        return p
    raise FileNotFoundError(f"config {s!r} is neither a packaged config ({', '.join(CONFIG_NAMES) or 'none'}) "
                            "nor an existing YAML file")


def policy_path(name_or_path: str | Path) -> Path:
    """The ``model.zip`` of a packaged policy name (``"ppo_default"``), of a run folder that
    holds one, or of a path to an existing zip.

    Raises
    ------
    FileNotFoundError
        Neither a packaged name nor an existing model; the message lists the names.
    """
    s = str(name_or_path)
    if is_name(s) and s in POLICY_NAMES:
        return policy_dir() / s / "model.zip"
    p = Path(s).expanduser()
    if p.is_dir() and (p / "model.zip").is_file():
        return p / "model.zip"
    if p.is_file():
        return p
    raise FileNotFoundError(f"policy {s!r} is neither a packaged policy ({', '.join(POLICY_NAMES) or 'none'}) "
                            "nor an existing model.zip (or a folder holding one)")
