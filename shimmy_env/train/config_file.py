"""Reading a training config file: bounded YAML that refuses duplicate keys, and ``base:`` deltas.

A key repeated in one mapping of a config file is an error naming both lines (PyYAML's
SafeLoader would keep the last one silently).  The input is bounded before it is built: at
most :data:`~shimmy_env.limits.MAX_CONFIG_BYTES` bytes, :data:`~shimmy_env.limits.MAX_YAML_NODES`
nodes, nested at most :data:`~shimmy_env.limits.MAX_NESTING` deep, and no aliases (``*name``:
no config needs them, and a few nested aliases expand to billions of values, the "billion
laughs"); each is a :class:`ConfigError` naming the line.

A config file can be a *delta* over a packaged config (:data:`shimmy_env.resources.CONFIG_NAMES`):
a top-level ``base: <name>`` next to the sections it changes::

    base: ppo_realistic
    NLGShimmy-v0:
      gamma: 0.99                 # replaces the base's value
      env_kwargs:
        reward: {effort: 1.0}     # merged into the base's env_kwargs.reward, key by key
    shimmy_env:
      pretrain: {target_scale: 1.0}

The merge rule (:func:`merge`): where the base and the file both hold a mapping under the same
key, the two mappings are merged key by key, recursively; anywhere else the file's value
replaces the base's (a scalar, a ``null``, a list: lists are never merged or appended). Keys of
the base the file does not name are kept; no key of the base can be removed. The merged mapping
is then validated like a full file (:func:`shimmy_env.train.config.validate`: unknown keys are
errors). ``base`` must name a packaged config (not a path), and a packaged config cannot itself
have a ``base`` (no chains, hence no cycles).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from shimmy_env.limits import MAX_CONFIG_BYTES, MAX_NESTING, MAX_YAML_NODES

__all__ = ["ConfigError", "merge", "read_config", "read_yaml", "resolve_base"]


class ConfigError(ValueError):
    """An invalid training configuration (names the key and the file)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader that refuses a key repeated in one mapping (SafeLoader keeps the last),
    an alias, more than :data:`MAX_YAML_NODES` nodes and nesting deeper than :data:`MAX_NESTING`
    (while composing, before anything is built)."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102
        event = self.peek_event()
        problem = None
        if isinstance(event, yaml.AliasEvent):
            problem = f"alias *{event.anchor} (a config file takes no aliases: write the value out)"
        elif self._depth >= MAX_NESTING:
            problem = f"nested more than {MAX_NESTING} deep"
        elif self._nodes >= MAX_YAML_NODES:
            problem = f"more than {MAX_YAML_NODES} values"
        if problem is not None:
            raise yaml.composer.ComposerError(None, None, problem, event.start_mark)
        self._depth += 1
        self._nodes += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=True)
        try:
            first = seen.get(key)
        except TypeError:  # an unhashable key: SafeLoader's own message below
            break
        if first is not None:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"duplicate key {key!r} (first at line {first}; YAML would keep the last)", key_node.start_mark)
        seen[key] = key_node.start_mark.line + 1
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def read_yaml(file: Path) -> Any:
    """The data of a YAML config file, read with a safe loader that refuses duplicate keys.

    Raises
    ------
    ConfigError
        Not UTF-8, unreadable, malformed YAML, a Python tag, a key repeated in one mapping, an
        alias, too large or too deep (the message gives the line).
    """

    try:
        size = file.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{file}: {size} bytes is more than a config file may hold ({MAX_CONFIG_BYTES})")
        with file.open(encoding="utf-8") as f:
            return yaml.load(f, Loader=_UniqueKeyLoader)  # noqa: S506 - SafeLoader subclass, no object tags
    except UnicodeDecodeError:
        raise ConfigError(f"{file}: not a YAML text file (not UTF-8)") from None
    except yaml.YAMLError as e:  # malformed, or a !!python/ tag (safe loading constructs no objects)
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e)
        raise ConfigError(" ".join(f"{file}: invalid YAML{where}: {problem}".split())) from None
    except OSError as e:
        raise ConfigError(f"{file}: cannot read ({e.strerror or e})") from None


def read_config(path: str | Path) -> tuple[Path, Any]:
    """The file of a packaged config name or a path, and its data (:func:`read_yaml`, then
    :func:`resolve_base`).

    Raises
    ------
    ConfigError
        No such config (the message lists the packaged names), a path the system refuses
        (too long, ...), or the file's own errors.
    """
    from shimmy_env.resources import CONFIG_NAMES, config_path

    text = str(path)
    short = text if len(text) <= 80 else f"{text[:60]}...({len(text)} characters)"
    try:
        file = config_path(path)
    except FileNotFoundError:
        raise ConfigError(f"config file {short!r} does not exist (packaged configs: "
                          f"{', '.join(CONFIG_NAMES) or 'none'})") from None
    except OSError as e:
        raise ConfigError(f"config file {short!r}: cannot read ({e.strerror or type(e).__name__})") from None
    return file, resolve_base(read_yaml(file), file)


def merge(base: dict[str, Any], delta: dict[str, Any]) -> dict[str, Any]:
    """``delta`` merged onto ``base`` (neither is modified): for a key whose value is a mapping
    in both, the two mappings are merged the same way, recursively; for any other key the
    delta's value replaces the base's (scalars, ``None`` and lists alike: lists are replaced,
    never merged or appended); keys only in ``base`` are kept, keys only in ``delta`` added."""
    out = copy.deepcopy(base)
    for k, v in delta.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_base(raw: Any, file: Path) -> Any:
    """A delta config (top-level ``base``) merged onto its packaged base (:func:`merge`);
    anything else as is.

    Raises
    ------
    ConfigError
        ``base`` is not a packaged config name, or the base has a ``base`` of its own.
    """
    from shimmy_env.resources import CONFIG_NAMES, config_path


    if not isinstance(raw, dict) or "base" not in raw:
        return raw
    name = raw["base"]
    if not isinstance(name, str) or name not in CONFIG_NAMES:
        raise ConfigError(f"{file}: base = {name!r} is not a packaged config name; allowed: {list(CONFIG_NAMES)}")
    base_file = config_path(name)
    base_raw = read_yaml(base_file)
    if not isinstance(base_raw, dict):
        raise ConfigError(f"{base_file}: top level must be a mapping")
    if "base" in base_raw:
        raise ConfigError(f"{file}: base {name!r} has a base of its own ({base_raw['base']!r}); "
                          "a base must be a full config (no chains)")
    return merge(base_raw, {k: v for k, v in raw.items() if k != "base"})
