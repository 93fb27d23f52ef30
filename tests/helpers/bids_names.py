"""Test helper: a derivative dataset checked against BIDS's rules (the BIDS schema, via bidsschematools).

The BIDS validator 1.x does not look inside ``derivatives/``; this checks what its
rules say of a derivative dataset: ``dataset_description.json`` (``DatasetType``
derivative, ``GeneratedBy`` with a name, version and code URL, ``SourceDatasets``),
every file name (entities known, in the schema's order, each once, labels
alphanumeric; ``desc`` labels listed in ``descriptions.tsv``; a BIDS suffix with an
extension its derivative rule allows, or one of the documented custom suffixes and
departures of :mod:`pipeline.derivatives`), files in the ``sub-<id>/<datatype>/``
folder their name says, and a JSON sidecar beside every TSV naming each of its columns.
"""

from __future__ import annotations

import fnmatch
import json
import re
from functools import lru_cache
from pathlib import Path

import pandas as pd

from pipeline.derivatives import BIDS_IGNORE, CUSTOM_SUFFIXES, EXTENSION_DEPARTURES
from pipeline.table_schemas import sidecar_path

_ROOT_FILES = {"dataset_description.json", "descriptions.tsv", "descriptions.json", "README", "README.md",
               "CHANGES", "LICENSE", ".bidsignore"}
_NAME = re.compile(r"^(?P<entities>(?:[a-zA-Z]+-[a-zA-Z0-9]+_)+)(?P<suffix>[a-zA-Z0-9]+)(?P<extension>(?:\.\w+)+)$")


@lru_cache(maxsize=1)
def _schema():
    from bidsschematools import schema

    return schema.load_schema()


@lru_cache(maxsize=1)
def _entity_order() -> dict[str, tuple[int, str]]:
    """``{entity key (sub, task, desc, …): (position, entity name)}`` in BIDS's order."""
    loaded = _schema()
    return {loaded.objects.entities[name]["name"]: (index, name) for index, name in enumerate(loaded.rules.entities)}


@lru_cache(maxsize=1)
def _derivative_rules() -> dict[tuple[str, str], tuple[set[str], set[str]]]:
    """``{(datatype, suffix): (entities allowed, extensions allowed)}`` of BIDS's preprocessed-data rules."""
    rules: dict[tuple[str, str], tuple[set[str], set[str]]] = {}
    for rule in _schema().rules.files.deriv.preprocessed_data.values():
        for datatype in rule.get("datatypes", []) or [""]:
            for suffix in rule["suffixes"]:
                entities, extensions = rules.setdefault((datatype, suffix), (set(), set()))
                entities.update(rule["entities"])
                extensions.update(rule["extensions"])
    return rules


def name_problems(path: Path, root: Path, desc_labels: set[str]) -> list[str]:
    """What is wrong with one derivative file's name and place (empty: nothing)."""
    relative = path.relative_to(root)
    name = path.name
    if len(relative.parts) == 1:
        return [] if name in _ROOT_FILES else [f"{relative}: not a file BIDS allows at a dataset's root"]
    match = _NAME.match(name)
    if match is None:
        return [f"{relative}: not <entities>_<suffix>.<extension>"]
    pairs = [pair.split("-", 1) for pair in match["entities"].rstrip("_").split("_")]
    keys = [key for key, _ in pairs]
    order = _entity_order()
    problems = [f"{relative}: unknown entity {key}-" for key in keys if key not in order]
    known = [key for key in keys if key in order]
    if known != sorted(known, key=lambda key: order[key][0]) or len(set(known)) != len(known):
        problems.append(f"{relative}: entities {keys} not in BIDS's order, or repeated")
    labels = dict(pairs)
    if keys[:1] != ["sub"] or relative.parts[0] != f"sub-{labels['sub']}" or len(relative.parts) != 3:
        return [*problems, f"{relative}: not in sub-<label>/<datatype>/ of its own sub- label"]
    if "desc" in labels and labels["desc"] not in desc_labels:
        problems.append(f"{relative}: desc-{labels['desc']} is not in descriptions.tsv")
    datatype, suffix, extension = relative.parts[1], match["suffix"], match["extension"]
    rule = _derivative_rules().get((datatype, suffix))
    if rule is not None:
        entities, extensions = rule
        names = {order[key][1] for key in known}
        problems += [f"{relative}: entity {entity} is not allowed for _{suffix} in {datatype}/"
                     for entity in sorted(names - entities)]
        required = {entity for entity, level in rule_levels(datatype, suffix).items() if level == "required"}
        problems += [f"{relative}: entity {entity} is required for _{suffix}" for entity in sorted(required - names)]
        if extension not in extensions and extension not in EXTENSION_DEPARTURES.get(suffix, ()):
            problems.append(f"{relative}: {extension} is neither an extension of _{suffix} nor a documented departure")
    elif suffix not in CUSTOM_SUFFIXES:
        problems.append(f"{relative}: _{suffix} is neither a BIDS suffix of {datatype}/ nor a documented one")
    return problems


def rule_levels(datatype: str, suffix: str) -> dict[str, str]:
    """The entities' levels (``required``/``optional``) in BIDS's derivative rule(s) of a suffix."""
    levels: dict[str, str] = {}
    for rule in _schema().rules.files.deriv.preprocessed_data.values():
        if suffix in rule["suffixes"] and datatype in (rule.get("datatypes", []) or [""]):
            for entity, level in rule["entities"].items():
                level = level if isinstance(level, str) else level["level"]
                if levels.get(entity) != "required":
                    levels[entity] = level
    return levels


def ignored(relative: Path) -> bool:
    """Whether the derivative dataset's ``.bidsignore`` (:data:`pipeline.derivatives.BIDS_IGNORE`) lists it."""
    text = relative.as_posix()
    return any(text.startswith(pattern) if pattern.endswith("/") else fnmatch.fnmatch(text, pattern)
               for pattern in BIDS_IGNORE)


def derivative_problems(root: Path) -> list[str]:
    """Every problem of a derivative dataset under BIDS's rules (empty: none)."""
    problems = []
    description = json.loads((root / "dataset_description.json").read_text())
    if description.get("DatasetType") != "derivative":
        problems.append("dataset_description.json: DatasetType is not derivative")
    generated = description.get("GeneratedBy") or [{}]
    if not all(generated[0].get(key) for key in ("Name", "Version", "CodeURL")):
        problems.append("dataset_description.json: GeneratedBy lacks a Name, Version or CodeURL")
    if not description.get("SourceDatasets") or not description.get("BIDSVersion"):
        problems.append("dataset_description.json: no SourceDatasets or BIDSVersion")
    if (root / ".bidsignore").read_text().split() != list(BIDS_IGNORE):
        problems.append(".bidsignore: not the documented list")
    desc_labels = set(pd.read_csv(root / "descriptions.tsv", sep="\t", dtype=str)["desc_id"])
    for path in sorted(root.rglob("*")):
        relative = path.relative_to(root)
        if path.is_dir() or any(part.startswith(".") for part in relative.parts[:-1]):
            continue
        if not ignored(relative) and not relative.name.startswith("."):
            problems += name_problems(path, root, desc_labels)
        if relative.name.endswith((".tsv", ".tsv.gz")):
            problems += sidecar_problems(path, relative)
    return problems


def sidecar_problems(tsv: Path, relative: Path) -> list[str]:
    """Whether a TSV has its JSON sidecar describing every column (with units where it has one)."""
    sidecar = sidecar_path(tsv)
    if not sidecar.is_file():
        return [f"{relative}: no JSON sidecar {sidecar.name}"]
    described = json.loads(sidecar.read_text())
    columns = list(pd.read_csv(tsv, sep="\t", nrows=0).columns)
    problems = [f"{relative}: column {column} is not in {sidecar.name}" for column in columns
                if not (described.get(column) or {}).get("Description")]
    if list(described) != columns:
        problems.append(f"{relative}: {sidecar.name} describes {list(described)}, the TSV has {columns}")
    return problems
