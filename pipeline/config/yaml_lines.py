"""A YAML loader that keeps line numbers, for messages that say where a problem is."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import InputError


class LineMapping(dict):
    """A YAML mapping that remembers the line of each key and any repeated keys."""

    line: int
    key_lines: dict[Any, int]
    repeated: list[tuple[Any, int]]


class LineSequence(list):
    """A YAML sequence that remembers the line of each item."""

    line: int
    item_lines: list[int]


class _LineLoader(yaml.SafeLoader):
    """PyYAML's safe loader, keeping line numbers (1-based) for the error messages."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> LineMapping:
    loader.flatten_mapping(node)
    mapping = LineMapping()
    mapping.line, mapping.key_lines, mapping.repeated = node.start_mark.line + 1, {}, []
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        line = key_node.start_mark.line + 1
        if key in mapping:
            mapping.repeated.append((key, line))
        mapping[key] = loader.construct_object(value_node, deep=True)
        mapping.key_lines[key] = line
    return mapping


def _construct_sequence(loader: _LineLoader, node: yaml.SequenceNode) -> LineSequence:
    sequence = LineSequence(loader.construct_object(child, deep=True) for child in node.value)
    sequence.line = node.start_mark.line + 1
    sequence.item_lines = [child.start_mark.line + 1 for child in node.value]
    return sequence


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def read_yaml(path: Path, what: str = "manifest") -> Any:
    """Parse a YAML (or JSON) file, keeping the line of every key and list item.

    Parameters
    ----------
    path : Path
    what : str
        What the file is, for the messages ("manifest", "ICA override").

    Returns
    -------
    Any
        Mappings as :class:`LineMapping`, lists as :class:`LineSequence`, scalars as PyYAML reads them.

    Raises
    ------
    InputError
        When the file is missing, a folder, not UTF-8 text, or not valid YAML (with line and column).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, f"no such {what} file") from None
    except IsADirectoryError:
        raise InputError(path, f"is a folder, not a {what} file") from None
    except UnicodeDecodeError as err:
        raise InputError(path, f"not a text file (not UTF-8 at byte {err.start})") from None
    try:
        return yaml.load(text, Loader=_LineLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise InputError(path, f"YAML syntax error at {where}: {err.problem or err.context}") from None
    except yaml.YAMLError as err:
        raise InputError(path, f"YAML syntax error: {err}") from None
