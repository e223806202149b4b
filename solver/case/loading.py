"""Reading a case file: safe YAML with each key once, and ``--set key.path=value`` overrides
(parsed as YAML scalars, never evaluated)."""
from __future__ import annotations

import os

import yaml

from solver.case.schema import CaseError
from solver.util.textfile import excerpt, read_text_file


# The most nodes a case file (or a --set value) may expand to, aliases counted at every use: a
# case file has a few hundred; an alias bomb ("billion laughs") has billions.
YAML_NODES_MAX = 100_000


def _expanded_nodes(node, memo, active):
    """Nodes of ``node`` with every alias expanded, counted once per distinct node (memo), so the
    count costs the size of the document, not of its expansion; a recursive alias is refused."""
    key = id(node)
    if key in memo:
        return memo[key]
    if key in active:
        raise CaseError("an alias refers to a node that contains it (a recursive YAML alias)")
    active.add(key)
    if isinstance(node, yaml.SequenceNode):
        n = 1 + sum(_expanded_nodes(c, memo, active) for c in node.value)
    elif isinstance(node, yaml.MappingNode):
        n = 1 + sum(_expanded_nodes(k, memo, active) + _expanded_nodes(v, memo, active)
                    for k, v in node.value)
    else:
        n = 1
    active.discard(key)
    memo[key] = min(n, YAML_NODES_MAX + 1)
    return memo[key]


def load_bounded(text, loader=None, what="YAML"):
    """Parse YAML ``text`` with ``loader`` (a SafeLoader class) after counting the nodes it
    would expand to: more than YAML_NODES_MAX (an alias bomb) or a recursive alias is a
    CaseError, before anything is built."""
    loader = loader or yaml.SafeLoader
    ld = loader(text)
    try:
        try:
            node = ld.get_single_node()
            if node is None:
                return None
            n = _expanded_nodes(node, {}, set())
        except RecursionError:
            raise CaseError(f"{what}: nested too deeply") from None
        if n > YAML_NODES_MAX:
            raise CaseError(f"{what}: expands to more than {YAML_NODES_MAX:,} values (YAML "
                            "anchors and aliases repeated inside each other); allowed: up to "
                            f"{YAML_NODES_MAX:,}")
        try:
            return ld.construct_document(node)
        except RecursionError:
            raise CaseError(f"{what}: nested too deeply") from None
    finally:
        ld.dispose()


def set_by_path(raw: dict, assignment: str) -> None:
    """Apply one ``key.path=value`` override (value parsed as a YAML scalar, never evaluated)."""
    if not isinstance(assignment, str) or "=" not in assignment:
        raise CaseError(f"--set {excerpt(assignment)}: expected key.path=value")
    path, text = assignment.split("=", 1)
    try:
        value = load_bounded(text, yaml.SafeLoader, f"--set {path.strip()}") if text.strip() \
            else None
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
        raw = load_bounded(text, _UniqueKeyLoader)  # a SafeLoader subclass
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
    sf = raw.get("start_from")
    if isinstance(sf, dict) and isinstance(sf.get("run"), str) and not os.path.isabs(sf["run"]):
        # the parent run's path is relative to the case file, as a motion table's
        sf["run"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)),
                                                  sf["run"]))
    motion = raw.get("motion")
    if isinstance(motion, dict) and isinstance(motion.get("file"), str) \
            and not os.path.isabs(motion["file"]):
        # a motion table's path is relative to the case file
        motion["file"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)),
                                                       motion["file"]))
    return raw


# ----------------------------------------------------------------------------------------------