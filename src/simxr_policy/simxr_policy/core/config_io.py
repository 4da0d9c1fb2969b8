"""
Frozen dataclass configs from nested dicts (YAML files) and ``a.b=value`` overrides.

Types are taken from the dataclass annotations: ``int``, ``float``, ``bool``, ``str``,
``tuple[X, ...]``, ``X | None`` and nested dataclasses. Unknown keys and values of the
wrong type raise PolicyConfigError naming the key, so a typo in a config file never passes
silently.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Iterable

from simxr_policy.errors import PolicyConfigError
import yaml


def _convert(value: Any, hint: Any, key: str) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(value, inner[0], key)
    if dataclasses.is_dataclass(hint):
        if dataclasses.is_dataclass(value):
            return value
        if not isinstance(value, dict):
            raise PolicyConfigError(f'config key {key!r} must be a mapping, got {value!r}')
        return from_dict(hint, value, prefix=key + '.')
    if origin is tuple:
        if isinstance(value, str):
            value = [v for v in value.split(',') if v]
        if not isinstance(value, (list, tuple)):
            raise PolicyConfigError(f'config key {key!r} must be a list, got {value!r}')
        (item, *_) = typing.get_args(hint)
        return tuple(_convert(v, item, key) for v in value)
    if hint is bool:
        if isinstance(value, str) and value.lower() in ('true', 'false', '1', '0'):
            return value.lower() in ('true', '1')
        if not isinstance(value, bool):
            raise PolicyConfigError(f'config key {key!r} must be true or false, got {value!r}')
        return value
    if hint in (int, float, str):
        try:
            out = hint(value)
        except (TypeError, ValueError):
            raise PolicyConfigError(f'config key {key!r} must be a {hint.__name__}, got '
                                    f'{value!r}') from None
        if hint is int and isinstance(value, float) and value != out:
            raise PolicyConfigError(f'config key {key!r} must be an integer, got {value!r}')
        return out
    return value


def from_dict(cls: type, data: dict[str, Any], prefix: str = '') -> Any:
    """Build dataclass ``cls`` from ``data``; missing keys keep their defaults."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise PolicyConfigError(f'unknown config keys {[prefix + k for k in unknown]}; valid '
                                f'keys here: {", ".join(prefix + n for n in sorted(names))}')
    kwargs = {k: _convert(v, hints[k], prefix + k) for k, v in data.items()}
    return cls(**kwargs)


def to_dict(config: Any) -> dict[str, Any]:
    """Nested plain dict (tuples become lists) of a dataclass config."""
    def plain(v: Any) -> Any:
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v
    return plain(dataclasses.asdict(config))


def apply_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return ``data`` with ``a.b=value`` overrides applied (values parsed as YAML)."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    for item in overrides:
        if '=' not in item:
            raise PolicyConfigError(f'override {item!r} must look like key.sub=value')
        key, raw = item.split('=', 1)
        value = yaml.safe_load(raw) if raw else ''
        node = out
        parts = key.strip().split('.')
        for part in parts[:-1]:
            child = node.get(part)
            node[part] = dict(child) if isinstance(child, dict) else {}
            node = node[part]
        node[parts[-1]] = value
    return out


def load_yaml(path: str) -> dict[str, Any]:
    """Read a YAML mapping (an empty file is an empty mapping)."""
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f) or {}
    except OSError as exc:
        raise PolicyConfigError(f'cannot read config file {path}: {exc}') from None
    except yaml.YAMLError as exc:
        raise PolicyConfigError(f'config file {path} is not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise PolicyConfigError(f'config file {path} must hold a mapping of settings')
    return data
