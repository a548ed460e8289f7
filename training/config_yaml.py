"""Training configs from YAML: Drake's ``yaml_load_typed`` on (nested) dataclasses.

Every key must be a field of the schema (an unknown key is rejected with its name) and every
value must have the field's type. Drake's loader sets the fields of the schema's default one by
one, which a frozen dataclass forbids: a frozen schema (e.g. ``RewardConfig``) is loaded through
a mutable mirror of itself and then built, so its ``__post_init__`` checks run. Schemas hold
scalars, ``X | None``, lists, dicts and dataclasses (no tuples or Enums: the loader does not
check those).
"""

import dataclasses
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

_MIRRORS: dict = {}


def _mirror_type(t):
    if _is_dataclass_type(t):
        return _mirror(t)
    return t


def _mirror(cls):
    if cls not in _MIRRORS:
        hints = typing.get_type_hints(cls)
        default = cls()
        fields = []
        for f in dataclasses.fields(cls):
            value = getattr(default, f.name)
            fields.append(
                (f.name, _mirror_type(hints[f.name]), dataclasses.field(default_factory=lambda v=value: _thaw(v)))
            )
        _MIRRORS[cls] = (dataclasses.make_dataclass(f"Yaml{cls.__name__}", fields), hints)
    return _MIRRORS[cls][0]


def _thaw(value):
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        mirror = _mirror(type(value))
        return mirror(**{f.name: _thaw(getattr(value, f.name)) for f in dataclasses.fields(value)})
    if isinstance(value, list):
        return [_thaw(v) for v in value]
    if isinstance(value, dict):
        return {k: _thaw(v) for k, v in value.items()}
    return value


def _build(cls, loaded):
    hints = _MIRRORS[cls][1]
    kwargs = {}
    for f in dataclasses.fields(cls):
        value = getattr(loaded, f.name)
        t = hints[f.name]
        kwargs[f.name] = _build(t, value) if _is_dataclass_type(t) else value
    return cls(**kwargs)


def _is_dataclass_type(t) -> bool:
    return dataclasses.is_dataclass(t) and isinstance(t, type)


def _check_lists(cls, data, where: str) -> None:
    """Drake's loader reads a string given for a list field as its characters, and does not
    check tuple fields: both rejected here."""
    if not isinstance(data, dict):
        return
    hints = typing.get_type_hints(cls)
    for name, value in data.items():
        t = hints.get(name)
        if t is None:
            continue
        options = typing.get_args(t) if isinstance(t, types.UnionType) else (t,)
        if _is_dataclass_type(t):
            _check_lists(t, value, f"{where}{name}.")
        elif any(o is tuple or typing.get_origin(o) is tuple for o in options):
            raise ValueError(f"{where}{name}: a tuple field, which YAML cannot set")
        elif any(typing.get_origin(o) is list for o in options) and not (value is None or isinstance(value, list)):
            raise ValueError(f"{where}{name}: expected a list, got {value!r}")


def load_config(schema, path, migrate=None):
    """``schema`` loaded from the YAML file ``path`` (ValueError naming the file and the problem).

    ``migrate`` (optional) rewrites the parsed mapping first, for keys of older records."""
    text = Path(path).read_text()
    data = yaml.safe_load(text)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of {schema.__name__} fields")
    try:
        if migrate is not None:
            data = migrate(dict(data))
        _check_lists(schema, data, "")
        loaded = yaml_load_typed(schema=_mirror(schema), data=yaml.safe_dump(data, sort_keys=False))
    except (RuntimeError, ValueError, TypeError) as e:
        raise ValueError(f"{path}: {e}") from e
    return _build(schema, loaded)
