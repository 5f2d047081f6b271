"""Reading untrusted text files (scenarios in YAML, step files in JSON) into plain Python
values, refusing with one InputError what would hurt the reader: a file too large, bytes that
are not UTF-8, nesting too deep, YAML aliases that expand to too many values, duplicate keys
(where silently the last one would win), NaN or infinity in JSON, and integers too long to be
a count or a coordinate. The bounds are those of :mod:`mjtrack.limits`."""

import json
import math
import re
from pathlib import Path

import numpy as np
import yaml

from mjtrack import limits
from mjtrack.errors import InputError


def read_text(path) -> str:
    """The file's text, decoded as UTF-8 (a UTF-8 byte-order mark is allowed)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > limits.FILE_BYTES:
            raise InputError(str(path), f"is {size} bytes, over the limit of "
                                        f"{limits.FILE_BYTES} bytes (see docs/limits.md)")
        # at most one byte past the limit: a device or pipe (/dev/zero) has no size to stat
        # and would be read until memory runs out
        with path.open("rb") as stream:
            data = stream.read(limits.FILE_BYTES + 1)
    except OSError as error:
        raise InputError(str(path), f"cannot be read ({error.strerror or error})") from None
    if len(data) > limits.FILE_BYTES:
        raise InputError(str(path), f"holds more than the limit of {limits.FILE_BYTES} bytes "
                                    "(see docs/limits.md)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise InputError(str(path), f"is not UTF-8 text (byte 0x{data[error.start]:02x} at "
                                    f"offset {error.start}); save it as UTF-8") from None


def load_yaml(path) -> object:
    return parse_yaml(read_text(path), str(path))


def load_json(path) -> object:
    return parse_json(read_text(path), str(path))


def parse_yaml(text: str, source: str) -> object:
    """Decode YAML with a safe loader that refuses duplicate keys and bounds depth and the
    values that aliases expand to."""
    try:
        # the reader checks the text for unprintable characters as it is built
        loader = _Loader(text)
        try:
            data = loader.get_single_data()
        finally:
            loader.dispose()
    except (yaml.YAMLError, ValueError, RecursionError) as error:
        raise InputError(source, f"is not valid YAML ({_first_line(error)})") from None
    check_size(data, source)
    return data


def parse_json(text: str, source: str) -> object:
    """Decode JSON, refusing NaN, infinity, duplicate keys, deep nesting and long integers."""
    try:
        data = json.loads(text, parse_constant=_refuse_constant(source),
                          parse_int=_bounded_int(source), object_pairs_hook=_unique_pairs(source))
    except json.JSONDecodeError as error:
        raise InputError(source, f"is not valid JSON ({error.msg} at line {error.lineno})"
                         ) from None
    except RecursionError:
        raise InputError(source, f"nests deeper than the limit of {limits.DEPTH} levels"
                         ) from None
    check_size(data, source)
    return data


def check_size(data, source: str) -> None:
    """Refuse a decoded document deeper than ``limits.DEPTH`` or with more than
    ``limits.ITEMS`` values, counting a shared (aliased) value each time it appears, and
    integers longer than ``limits.DIGITS`` digits. Stops as soon as a bound is passed, so it
    is bounded however much an alias would expand."""
    stack = [(data, 1)]
    count = 0
    bound = 10 ** limits.DIGITS
    while stack:
        value, depth = stack.pop()
        count += 1
        if count > limits.ITEMS:
            raise InputError(source, f"holds more than {limits.ITEMS} values (aliases "
                                     "expanded; see docs/limits.md)")
        if depth > limits.DEPTH:
            raise InputError(source, f"nests deeper than the limit of {limits.DEPTH} levels")
        if isinstance(value, dict):
            stack.extend((item, depth + 1) for pair in value.items() for item in pair)
        elif isinstance(value, list | tuple | set):
            stack.extend((item, depth + 1) for item in value)
        elif isinstance(value, int) and not isinstance(value, bool) and abs(value) >= bound:
            raise InputError(source, f"holds an integer of more than {limits.DIGITS} digits")


def _first_line(error: Exception) -> str:
    mark = getattr(error, "problem_mark", None)
    problem = getattr(error, "problem", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}"
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _refuse_constant(source: str):
    def refuse(name: str):
        raise InputError(source, f"holds {name}, which is not a finite number")
    return refuse


def _bounded_int(source: str):
    def parse(text: str) -> int:
        if len(text.lstrip("-")) > limits.DIGITS:
            raise InputError(source, f"holds an integer of more than {limits.DIGITS} digits")
        return int(text)
    return parse


def _unique_pairs(source: str):
    def build(pairs: list) -> dict:
        out = {}
        for key, value in pairs:
            if key in out:
                raise InputError(source, f"has the key {key!r} twice in one object")
            out[key] = value
        return out
    return build


class _Loader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate and unhashable keys, nodes nested deeper than
    ``limits.DEPTH`` (before the recursive composer can overflow the stack) and integers
    longer than ``limits.DIGITS`` digits (before ``int`` parses them)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > limits.DEPTH:
                raise yaml.YAMLError(f"nests deeper than the limit of {limits.DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"a mapping key must be a scalar, found {type(key).__name__}",
                        key_node.start_mark) from None
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"the key {key!r} appears twice in one mapping",
                        key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        digits = sum(ch.isdigit() for ch in str(node.value))
        if digits > limits.DIGITS:
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of more than {limits.DIGITS} digits", node.start_mark)
        return super().construct_yaml_int(node)


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
# YAML 1.1 reads an exponent without a dot (2e-3, 1E5) as a string; users mean a number, as
# YAML 1.2 and JSON read it
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def jsonable(value, depth: int = 0):
    """``value`` as plain JSON data: numpy arrays and scalars become lists and numbers, tuples
    lists, NaN and infinity null (JSON has neither). Raises TypeError for anything else, and
    ValueError beyond ``limits.DEPTH`` levels."""
    if depth > limits.DEPTH:
        raise ValueError(f"nests deeper than {limits.DEPTH} levels")
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.generic | np.ndarray):
        return jsonable(value.tolist(), depth)
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str | int | float | bool) and key is not None:
                raise TypeError(f"a key of type {type(key).__name__}")
            out[str(key) if not isinstance(key, str) else key] = jsonable(item, depth + 1)
        return out
    if isinstance(value, list | tuple):
        return [jsonable(item, depth + 1) for item in value]
    raise TypeError(f"a value of type {type(value).__name__}")


def dumps(value, indent: int | None = None) -> str:
    """Strict JSON (no NaN, no Infinity) for ``value`` (see :func:`jsonable`): one line, or
    indented by ``indent``."""
    return json.dumps(jsonable(value), allow_nan=False, indent=indent)
