"""
Fill a component's frozen config dataclass from ROS parameters.

Each field becomes one parameter named ``<prefix>.<field>`` (nested dataclasses nest the
prefix), declared with the dataclass default, so that ``--params-file`` YAML and
``-p name:=value`` work and ``ros2 param list`` would show every setting with its default.
"""

import dataclasses
from typing import Any, get_type_hints, Optional, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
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


def declare_config(node: Node, cls: type[ConfigT], prefix: str = '',
                   defaults: Optional[ConfigT] = None) -> ConfigT:
    """
    Declare one parameter per field of ``cls`` and return the filled instance.

    ``defaults`` (an instance of ``cls``) overrides the dataclass defaults. A field whose
    default is None (a disabled threshold) takes any type, or ``~`` (null) in YAML.
    """
    hints = get_type_hints(cls)
    values = {}
    for field in dataclasses.fields(cls):
        name = f'{prefix}.{field.name}' if prefix else field.name
        default = _default(field, defaults)
        if dataclasses.is_dataclass(default):
            values[field.name] = declare_config(node, type(default), name, default)
            continue
        descriptor = ParameterDescriptor(dynamic_typing=default is None)
        value = node.declare_parameter(name, default, descriptor).value
        if hints.get(field.name) is float and isinstance(value, int):
            value = float(value)
        if isinstance(default, tuple):
            value = tuple(value)
        values[field.name] = value
    return cls(**values)
