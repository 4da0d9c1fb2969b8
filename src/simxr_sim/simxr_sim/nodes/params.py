"""
Fill a component's frozen config dataclass from ROS parameters.

Each field becomes one parameter named ``<prefix>.<field>`` (nested dataclasses nest the
prefix), declared with the dataclass default, so that ``--params-file`` YAML and
``-p name:=value`` work and ``ros2 param list`` would show every setting with its default.
"""

import dataclasses
import types
import typing
from typing import Any, get_type_hints, Optional, TypeVar

from rclpy.node import Node

ConfigT = TypeVar('ConfigT')


def _default(field: dataclasses.Field, defaults: Any) -> Any:
    if defaults is not None:
        return getattr(defaults, field.name)
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise TypeError(f'config field {field.name} has no default; give it one')


def _optional_number(hint: Any) -> Optional[type]:
    """Return float or int for ``float | None`` / ``int | None`` hints, else None."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = set(typing.get_args(hint))
        if type(None) in args and len(args) == 2:
            (number,) = args - {type(None)}
            return number if number in (float, int) else None
    return None


def declare_config(node: Node, cls: type[ConfigT], prefix: str = '',
                   defaults: Optional[ConfigT] = None) -> ConfigT:
    """
    Declare one parameter per field of ``cls`` and return the filled instance.

    ``defaults`` (an instance of ``cls``) overrides the dataclass defaults. ROS parameters
    have no null: an optional number (``float | None``, a threshold that can be switched
    off) is a number parameter where any negative value means None (disabled).
    """
    hints = get_type_hints(cls)
    values = {}
    for field in dataclasses.fields(cls):
        name = f'{prefix}.{field.name}' if prefix else field.name
        default = _default(field, defaults)
        if dataclasses.is_dataclass(default):
            values[field.name] = declare_config(node, type(default), name, default)
            continue
        number = _optional_number(hints.get(field.name))
        if number is not None:
            declared = number(-1) if default is None else number(default)
            value = node.declare_parameter(name, declared).value
            values[field.name] = None if value < 0 else number(value)
            continue
        value = node.declare_parameter(name, default).value
        if hints.get(field.name) is float and isinstance(value, int):
            value = float(value)
        if isinstance(default, tuple):
            value = tuple(value)
        values[field.name] = value
    return cls(**values)
