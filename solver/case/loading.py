"""Reading a case file: safe YAML with each key once, and ``--set key.path=value`` overrides
(parsed as YAML scalars, never evaluated)."""
from __future__ import annotations

import os

import yaml

from solver.case.schema import CaseError
from solver.util.textfile import read_text_file


def set_by_path(raw: dict, assignment: str) -> None:
    """Apply one ``key.path=value`` override (value parsed as a YAML scalar, never evaluated)."""
    if "=" not in assignment:
        raise CaseError(f"--set {assignment!r}: expected key.path=value")
    path, text = assignment.split("=", 1)
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError:
        value = text
    parts = path.strip().split(".")
    node = raw
    for p in parts[:-1]:
        if p not in node or node[p] is None:
            node[p] = {}
        if not isinstance(node[p], dict):
            raise CaseError(f"--set {path}: '{p}' is not a mapping in the case file")
        node = node[p]
    node[parts[-1]] = value


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML that refuses a key given twice in one mapping (PyYAML keeps the last silently)."""


def _unique_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            continue  # (the default constructor reports it)
        if key in seen:
            raise CaseError(f"key '{key}' appears twice in one mapping (lines {seen[key] + 1} and "
                            f"{key_node.start_mark.line + 1}); allowed: each key once")
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


def load_raw(path: str, overrides=()) -> dict:
    """Read a case file (safe YAML, each key once) and apply ``--set`` overrides."""
    text = read_text_file(path, "case file", CaseError)
    try:
        raw = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except CaseError as exc:
        raise CaseError(f"case file '{path}': {exc}") from None
    except yaml.YAMLError as exc:
        line = str(exc).replace("\n", " ")
        raise CaseError(f"case file '{path}': not valid YAML ({line})") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise CaseError(f"case file '{path}': top level must be a mapping, got {type(raw).__name__}")
    for a in overrides:
        set_by_path(raw, a)
    motion = raw.get("motion")
    if isinstance(motion, dict) and isinstance(motion.get("file"), str) \
            and not os.path.isabs(motion["file"]):
        # a motion table's path is relative to the case file
        motion["file"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)),
                                                       motion["file"]))
    return raw


# ----------------------------------------------------------------------------------------------