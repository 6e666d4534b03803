"""Reading scenario dataclasses from YAML (``diagrams/*.yaml``), with one-line errors that name
the file and the field.

Shared by every builder.  :func:`load_scenario` reads a file in four steps, each of which turns
bad input into an :class:`~handover_drake.errors.InputError` that names the file:

1. read it: a missing file is a FileNotFoundError (with the packaged scenarios as a hint); an
   unreadable one keeps its OSError (PermissionError, IsADirectoryError), which names the file;
2. parse the YAML: a syntax error gives its line and column;
3. walk the document against the dataclass schema (:func:`check_document`): an unknown field, a
   wrong type or an unknown component tag is reported with its field path (``mocap.rate``),
   which Drake's loader does not give;
4. load it with Drake's typed loader (``yaml_load_typed``) and call the scenario's
   ``validate()``, which checks the ranges of the numbers (:func:`check_limits`).

The range checks are tables of field name -> :class:`Limit` (``{"rate": above(0)}``) that each
config dataclass keeps with its fields (its ``LIMITS``), checked by its ``validate(path)``; a
scenario's ``validate()`` checks its own fields and calls each entry's with the entry's path, so
a message names the field as the file does (``mocap.rate must be > 0, got 0.0``).
"""

from __future__ import annotations

import collections.abc
import dataclasses
import difflib
import errno
import math
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_data, yaml_load_typed

from handover_drake.errors import InputError


def load_scenario(schema, path: str | Path | None = None, *, data: str | None = None):
    """Read a scenario of dataclass type ``schema`` from a YAML file (or a YAML string).

    Bad input raises :class:`InputError` (a ValueError) naming the file and the field, or the
    OSError of reading the file (FileNotFoundError, PermissionError, ...).  If the scenario has a
    ``validate()`` method it is called, and its ValueError gets the file name too.
    """
    if (path is None) == (data is None):
        raise TypeError("load_scenario: give exactly one of path and data")
    where = "<string>"
    if path is not None:
        path = Path(path)
        where = str(path)
        if not path.exists():
            raise FileNotFoundError(errno.ENOENT, f"scenario file not found{_packaged_hint()}", where)
        try:
            data = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as error:
            raise InputError(f"{where}: not a YAML text file (byte {error.start} is not UTF-8)") from None
    document = parse_yaml(data, where)
    check_document(document, schema, where)
    try:
        scenario = yaml_load_typed(schema=schema, data=data)
    except (RuntimeError, ValueError, TypeError, AssertionError) as error:
        # What check_document does not foresee; Drake's own message, with the file name.
        raise InputError(f"{where}: {error}") from None
    validate = getattr(scenario, "validate", None)
    if validate is not None:
        try:
            validate()
        except ValueError as error:
            raise InputError(f"{where}: {error}") from None
    return scenario


def _packaged_hint() -> str:
    # Imported here: paths resolves the package data at import, which load_scenario's callers
    # already did; keeping it lazy keeps this module importable on its own.
    from handover_drake.paths import DIAGRAMS_DIR, packaged_scenarios

    return f" (the packaged scenarios are {', '.join(packaged_scenarios())} in {DIAGRAMS_DIR})"


def parse_yaml(data: str, where: str = "<string>"):
    """The raw YAML document, as Drake's loader sees it (component tags as a ``_tag`` key).

    A syntax error becomes an :class:`InputError` with its line and column.
    """
    try:
        document = yaml_load_data(data)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise InputError(f"{where}: malformed YAML{at}: {problem}") from None
    if document is None:
        raise InputError(f"{where}: the file is empty; a scenario is a mapping of fields ({{}} for all defaults)")
    return document


# ----------------------------------------------------------------------------------------------
# The document against the schema: unknown fields, wrong types, unknown component tags.

def check_document(document, schema, where: str = "<string>") -> None:
    """Raise :class:`InputError` at the first field of ``document`` that ``schema`` does not accept.

    ``document`` is the raw YAML (:func:`parse_yaml`); ``schema`` a dataclass.  Checks the field
    names, the component tags of ``Union`` fields, and the scalar types the way Drake's loader
    converts them (an int is a float, "1e-3" is a number, a bool is only true/false).
    """
    _check(document, schema, "", where)


def _show(value) -> str:
    if isinstance(value, collections.abc.Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return "null" if value is None else repr(value)


def _type_name(schema) -> str:
    return getattr(schema, "__name__", str(schema))


def _check(value, schema, field: str, where: str) -> None:
    label = field or "the top level"
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        if value is None and len(options) < len(args):
            return
        if len(options) == 1:
            return _check(value, options[0], field, where)
        if isinstance(value, collections.abc.Mapping):
            names = {_type_name(o): o for o in options}
            tag = value.get("_tag")
            if tag is None:
                chosen = options[0]  # Drake's rule: no tag means the first alternative
            else:
                chosen = names.get(tag.removeprefix("!"))
                if chosen is None:
                    valid = ", ".join(f"!{n}" for n in names)
                    raise InputError(f"{where}: unknown component '{tag}' for '{label}'; valid: {valid}")
            body = {k: v for k, v in value.items() if k != "_tag"}
            return _check(body, chosen, field, where)
        raise InputError(f"{where}: {label}: expected a component (e.g. !{_type_name(options[0])} {{}}), "
                         f"got {_show(value)}")
    if dataclasses.is_dataclass(schema):
        if not isinstance(value, collections.abc.Mapping):
            raise InputError(f"{where}: {label}: expected a mapping of fields, got {_show(value)}")
        if "_tag" in value:
            raise InputError(f"{where}: {label}: takes no component tag, got '{value['_tag']}'")
        hints = typing.get_type_hints(schema)
        names = [f.name for f in dataclasses.fields(schema)]
        for key, sub_value in value.items():
            path = f"{field}.{key}" if field else str(key)
            if key not in names:
                close = difflib.get_close_matches(str(key), names, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else f"; valid: {', '.join(names)}"
                raise InputError(f"{where}: unknown field '{path}'{hint}")
            _check(sub_value, hints[key], path, where)
        return
    if origin in (list, typing.List):
        if not isinstance(value, list):
            raise InputError(f"{where}: {label}: expected a list, got {_show(value)}")
        (item,) = args
        for i, sub_value in enumerate(value):
            _check(sub_value, item, f"{field}[{i}]", where)
        return
    if schema in (float, int, bool, str):
        if not _scalar_ok(value, schema):
            expected = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}[schema]
            raise InputError(f"{where}: {label}: expected {expected}, got {_show(value)}")
    # Anything else (numpy arrays, dicts, paths) is left to Drake's loader.


def _scalar_ok(value, schema) -> bool:
    """Whether Drake's loader converts ``value`` to ``schema`` (see its primitive conversions)."""
    if isinstance(value, (list, collections.abc.Mapping)) or value is None:
        return False
    if type(value) is schema:
        return True
    if schema is float:
        if type(value) is int:
            return True
        if isinstance(value, str):
            try:
                float(value)  # YAML reads 1e-3 (no dot) as a string; Drake parses it
                return True
            except ValueError:
                return False
    if schema is int:
        if type(value) is float:
            return value.is_integer()
        if isinstance(value, str):
            return re.fullmatch(r"[+-]?\d+", value.strip()) is not None
    if schema is bool:
        return value in ("true", "false")
    return False


# ----------------------------------------------------------------------------------------------
# Ranges: tables of field path -> Limit, checked by the configs' validate().

@dataclasses.dataclass(frozen=True)
class Limit:
    """What one field accepts: ``test(value)`` is True when it is fine; ``text`` says what it needs."""

    test: typing.Callable[[typing.Any], bool]
    text: str

    def problem(self, value) -> str | None:
        """None if ``value`` is fine, else ``"must be ..., got ..."``."""
        try:
            ok = bool(self.test(value))
        except (TypeError, ValueError):
            ok = False
        return None if ok else f"{self.text}, got {value!r}"


def _sequence(value) -> bool:
    """A list (as YAML gives it) or a tuple (as Python callers may)."""
    return isinstance(value, (list, tuple))


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def finite() -> Limit:
    """Any finite number."""
    return Limit(_number, "must be a finite number")


def above(low: float) -> Limit:
    """A finite number > ``low``."""
    return Limit(lambda v: _number(v) and v > low, f"must be > {low:g}")


def at_least(low: float) -> Limit:
    """A finite number >= ``low``."""
    return Limit(lambda v: _number(v) and v >= low, f"must be >= {low:g}")


def integer_at_least(low: int) -> Limit:
    """An integer >= ``low``."""
    return Limit(lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= low,
                 f"must be an integer >= {low}")


def between(low: float, high: float, *, low_open: bool = False, high_open: bool = False) -> Limit:
    """A number in the interval from ``low`` to ``high`` (closed unless said open)."""
    def test(v):
        return (_number(v) and (v > low if low_open else v >= low) and (v < high if high_open else v <= high))
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    return Limit(test, f"must be in {interval}")


def probability() -> Limit:
    """A chance per sample: in [0, 1)."""
    return between(0.0, 1.0, high_open=True)


def one_of(*choices: str) -> Limit:
    """One of the given strings."""
    return Limit(lambda v: v in choices, f"must be one of {', '.join(map(repr, choices))}")


def vector(size: int, each: Limit | None = None) -> Limit:
    """A list of ``size`` values, each finite (or each accepted by ``each``)."""
    each = each or finite()

    def test(v):
        return _sequence(v) and len(v) == size and all(each.problem(x) is None for x in v)
    return Limit(test, f"must be {size} values that each {each.text.removeprefix('must ')}")


def each(limit: Limit) -> Limit:
    """A list (any length) whose every value ``limit`` accepts."""
    return Limit(lambda v: _sequence(v) and all(limit.problem(x) is None for x in v),
                 f"must be a list whose values each {limit.text.removeprefix('must ')}")


def positive_range() -> Limit:
    """``[low, high]`` with 0 < low <= high (e.g. the shortest and longest burst)."""
    return Limit(lambda v: _sequence(v) and len(v) == 2 and all(map(_number, v)) and 0 < v[0] <= v[1],
                 "must be [low, high] with 0 < low <= high")


def time_windows() -> Limit:
    """A list of ``[start, end]`` windows with 0 <= start <= end."""
    def test(v):
        return _sequence(v) and all(
            _sequence(w) and len(w) == 2 and all(map(_number, w)) and 0 <= w[0] <= w[1] for w in v)
    return Limit(test, "must be a list of [start, end] windows with 0 <= start <= end")


def _field_path(key: str) -> str:
    """``"selector.confidence (delta_p)"`` -> ``"selector.confidence"`` (the label may name the symbol)."""
    return key.split(" (", 1)[0]


def _lookup(obj, path: str):
    for name in path.split("."):
        obj = getattr(obj, name)  # AttributeError: a stale limits table, a bug (the tests check it)
    return obj


def check_limits(obj, limits: dict[str, Limit], prefix: str = "") -> None:
    """Raise :class:`InputError` ``"<path> must be ..., got ..."`` for the first field out of range.

    ``limits`` maps a dotted field path of ``obj`` (optionally followed by `` (symbol)``, which
    the message keeps) to its :class:`Limit`; ``prefix`` is put before the path in the message
    (``"selector."`` when ``obj`` is the scenario's selector).  A field that is None (an unset
    Optional) is skipped.
    """
    for key, limit in limits.items():
        value = _lookup(obj, _field_path(key))
        if value is None:
            continue
        problem = limit.problem(value)
        if problem is not None:
            raise InputError(f"{prefix}{key} {problem}")
