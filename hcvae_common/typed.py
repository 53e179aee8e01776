"""Frozen config dataclasses to and from plain data (YAML), and as command-line flags.

A dataclass is its own schema: `from_data` checks each value against its field's type
(``str``, ``int``, ``float``, ``bool``, ``X | None``, ``tuple[float, ...]``, a nested
dataclass), `add_flags` makes one flag per field from its type, default and
``metadata={"help": ...}``, and `given_flags` reads back only the flags a user gave.

Drake's `pydrake.common.yaml.yaml_load_typed` is the model, but it does not fit: it sets
fields in place (our configs are frozen), reads no tuples, and its errors are
RuntimeErrors that do not name the file. This module is the small typed loader it would
be for frozen dataclasses.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import types
import typing
from pathlib import Path


class ConfigError(ValueError):
    """A config file or value that does not fit its schema (one line, naming the field)."""


def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _optional(tp) -> tuple[object, bool]:
    """(the type without None, whether None is allowed)."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0], len(args) < len(typing.get_args(tp))
    return tp, False


def value_of(tp, value, where: str):
    """`value` checked against (and converted to) the type `tp`; errors name `where`."""
    inner, nullable = _optional(tp)
    if nullable and isinstance(value, str) and value.strip().lower() in ("none", "null"):
        value = None
    if value is None:
        if nullable:
            return None
        raise ConfigError(f"{where}: a value is needed, got none")
    if dataclasses.is_dataclass(inner):
        if isinstance(value, inner):
            return value
        return from_data(inner, value, where=where)
    if typing.get_origin(inner) is tuple:
        if isinstance(value, str):
            value = [v for v in value.split(",") if v.strip()]
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        (item, *rest) = typing.get_args(inner)
        return tuple(value_of(item, v, f"{where}[{i}]") for i, v in enumerate(value))
    if inner is bool:
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text in ("on", "true", "yes", "1"):
            return True
        if text in ("off", "false", "no", "0"):
            return False
        raise ConfigError(f"{where}: expected on or off, got {value!r}")
    if inner is int:
        if isinstance(value, bool) or not _is_int(value):
            raise ConfigError(f"{where}: expected a whole number, got {value!r}")
        return int(value)
    if inner is float:
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: expected a number, got {value!r}") from None
        if isinstance(value, bool) or math.isnan(number):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return number
    if inner is str:
        if isinstance(value, dict | list):
            raise ConfigError(f"{where}: expected text, got {value!r}")
        return str(value)
    raise TypeError(f"{where}: the type {tp} is not supported")  # a programming error


def _is_int(value) -> bool:
    if isinstance(value, int):
        return True
    if isinstance(value, float):
        return value.is_integer()
    if isinstance(value, str):
        return value.strip().lstrip("+-").isdigit()
    return False


def from_data(cls, data, *, defaults=None, where: str = "", names: dict | None = None):
    """An instance of the dataclass `cls` from a mapping of its fields (a YAML document),
    each value checked against its field's type; fields not given keep `defaults`'
    values (an instance of `cls`; None: the field defaults). `names` maps a field to the
    name an error gives it (a flag); by default ``where.field``.

    Raises:
        ConfigError: an unknown field, or a value of the wrong type or out of its
            field's range (the dataclass's own `__post_init__` check), naming the field.
    """
    prefix = f"{where}." if where else ""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping of fields, got {data!r}")
    field_names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in field_names]
    if unknown:
        raise ConfigError(
            f"{prefix}{unknown[0]}: no such field of {cls.__name__}; fields: "
            + ", ".join(field_names)
        )
    hints = _hints(cls)
    base = defaults if defaults is not None else None
    values = {}
    for name in field_names:
        if name in data:
            sub_default = getattr(base, name) if base is not None else None
            if dataclasses.is_dataclass(_optional(hints[name])[0]) and isinstance(data[name], dict):
                inner = _optional(hints[name])[0]
                values[name] = from_data(
                    inner, data[name], defaults=sub_default, where=f"{prefix}{name}"
                )
            else:
                shown = (names or {}).get(name, f"{prefix}{name}")
                values[name] = value_of(hints[name], data[name], shown)
        elif base is not None:
            values[name] = getattr(base, name)
    try:
        return cls(**values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as e:
        # a config's own check says "<field>: why": shown with the field's flag, or its
        # place in a file
        head, sep, why = str(e).partition(": ")
        if sep and head in field_names:
            raise ConfigError(f"{(names or {}).get(head, prefix + head)}: {why}") from None
        raise ConfigError(f"{where + ': ' if where else ''}{e}") from None


def to_data(obj):
    """Plain data (dicts, lists, numbers, text, None) of a dataclass instance, for YAML."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_data(v) for v in obj]
    return obj


def load_yaml_text(cls, text: str, *, defaults=None, where: str = "--scenario-text"):
    """`from_data` of a YAML (or JSON) document in `text`."""
    import yaml

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not YAML ({str(e).splitlines()[0]})") from None
    try:
        return from_data(cls, data, defaults=defaults)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None


def load_yaml_file(cls, path, *, defaults=None):
    """`from_data` of the YAML file at `path`; the errors name the file."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as e:
        reason = getattr(e, "strerror", None) or "not a text file"
        raise ConfigError(f"{path}: cannot read it ({reason})") from None
    return load_yaml_text(cls, text, defaults=defaults, where=str(path))


def dump_yaml(obj) -> str:
    """A YAML document of a dataclass instance that `load_yaml_text` reads back equal."""
    import yaml

    return yaml.safe_dump(
        to_data(obj), sort_keys=False, allow_unicode=True, default_flow_style=None
    )


# --- flags ------------------------------------------------------------------------


def flag_of(field: dataclasses.Field) -> str:
    """The flag of a field: its metadata's ``flag``, or --the-field-name."""
    return field.metadata.get("flag", "--" + field.name.replace("_", "-"))


def flag_fields(cls) -> list[dataclasses.Field]:
    """The fields of `cls` that are flags: all but nested dataclasses and those whose
    metadata says ``flag=None`` (set in a scenario file only)."""
    hints = _hints(cls)
    return [
        f
        for f in dataclasses.fields(cls)
        if f.metadata.get("flag", "") is not None
        and not dataclasses.is_dataclass(_optional(hints[f.name])[0])
    ]


def add_flags(parser: argparse.ArgumentParser, cls, *, defaults=None) -> None:
    """One flag per field of `cls` (`flag_fields`): a boolean whose default is on gets
    ``--no-NAME``, one whose default is off ``--NAME``; the others take a value (a
    tuple as comma-separated numbers). A flag not given stays out of the namespace
    (`given_flags`), so a scenario file's values are not overridden by defaults."""
    defaults = defaults if defaults is not None else cls()
    hints = _hints(cls)
    for f in flag_fields(cls):
        default = getattr(defaults, f.name)
        text = f.metadata.get("help", "")
        tp, _ = _optional(hints[f.name])
        flag = flag_of(f)
        if tp is bool:  # a switch away from the default: --name, or --no-name where on
            name, action = ("--no-" + flag[2:], "store_false") if default else (flag, "store_true")
            parser.add_argument(
                name,
                dest=f.name,
                action=action,
                default=argparse.SUPPRESS,
                help=f"{text} (default: {'on' if default else 'off'})",
            )
            continue
        metavar = f.metadata.get("metavar")
        if metavar is None and typing.get_origin(tp) is tuple:
            metavar = "A,B,..."
        shown = (
            "none"
            if default is None
            else ",".join(map(str, default))
            if isinstance(default, tuple)
            else default
        )
        parser.add_argument(
            flag,
            dest=f.name,
            default=argparse.SUPPRESS,
            metavar=metavar,
            help=f"{text} (default: {shown})",
        )


def given_flags(cls, args: argparse.Namespace) -> dict:
    """The fields of `cls` the user gave as flags, as text or booleans (for `from_data`)."""
    names = {f.name for f in flag_fields(cls)}
    return {k: v for k, v in vars(args).items() if k in names}


def flag_names(cls) -> dict[str, str]:
    """Field name -> flag, for the fields that are flags (error messages name flags)."""
    return {f.name: flag_of(f) for f in flag_fields(cls)}
