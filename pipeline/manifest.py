"""The data manifest: which recordings to process, where, and with which parameters.

A manifest is a YAML file::

    dataset:
      root: data/simulated-quick            # relative to the manifest's folder
      derivatives: data/simulated-quick/derivatives   # default: <root>/derivatives
    simulate: {preset: quick, seed: 42}     # optional: generate the data when missing
    participants:
      - id: "01"
        recordings:                         # paths relative to dataset.root
          eyesopen:   {eeg: sub-01/eeg/sub-01_task-rest_acq-eyesopen_eeg.vhdr}
          openloop:   {eeg: sub-01/eeg/..._eeg.vhdr, robot: sub-01/beh/..._robot.mcap}
        exclude: "corrupted recording"      # optional: left out, with this reason
        ica_override: sub-01/ica_override.yaml   # optional, relative to dataset.root
    questionnaire: phenotype/questionnaire.tsv   # optional, relative to dataset.root
    parameters: {bandpass: {l_freq: 1.0}}        # optional overrides of the study's values

An ICA override file (YAML or JSON) names, per recording, the independent
components to reject or to keep whatever ADJUST decides. It is keyed by role,
because each recording has its own decomposition: component 3 of the
closed-loop ICA has nothing to do with component 3 of the eyes-open one::

    closedloop: {reject: [3], keep: [0]}
    openloop:   {reject: [1]}

A recording whose role the file does not list gets the automatic rejection
alone. A flat ``{reject: [...], keep: [...]}`` file is refused (it would apply
the same indices to every recording of the participant), and so is a role the
participant has no recording for. Whether an index exists in the recording's
ICA is known only when it is fitted: the cleaning chain checks that
(:meth:`ComponentOverride.check_components`).

:func:`load_manifest` checks all of it at once and raises one
:class:`ManifestError` listing every problem with its key path (e.g.
``participants[2].recordings.closedloop.eeg``, list indices counted from 0)
and its line in the file.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass, fields, is_dataclass, replace
from os import PathLike
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from pipeline.errors import InputError
from pipeline.parameters import Parameters, field_names, parameters_from_mapping, section_names
from pipeline.simulate.presets import PRESETS

#: The recording roles, in the order of a session.
ROLES: tuple[str, ...] = ("eyesopen", "eyesclosed", "openloop", "closedloop")

#: The presets of ``pipeline.simulate.dataset.simulate_dataset`` (the CLI's ``--preset`` choices).
SIMULATION_PRESETS: tuple[str, ...] = tuple(PRESETS)

#: The seed of a ``simulate:`` block that gives none (the CLI's ``--seed`` default).
DEFAULT_SIMULATION_SEED = 42

#: Participant ids are BIDS labels: letters and digits only.
_ID_PATTERN = re.compile(r"[A-Za-z0-9]+")

_TOP_KEYS = ("dataset", "simulate", "participants", "questionnaire", "parameters")
_DATASET_KEYS = ("root", "derivatives")
_SIMULATE_KEYS = ("preset", "seed")
_PARTICIPANT_KEYS = ("id", "recordings", "exclude", "ica_override")
_RECORDING_KEYS = ("eeg", "robot")
_OVERRIDE_KEYS = ("reject", "keep")


class ComponentOverride(NamedTuple):
    """One recording's entry of an ICA override file: components rejected or kept whatever ADJUST says.

    A named tuple of plain values: Snakemake tracks a rule's params by their ``repr``, so
    editing one role's entry reruns the cleaning of that recording and of no other.

    Parameters
    ----------
    reject, keep : tuple of int
        Indices of components of this recording's ICA, sorted, without repeats.
    file : str | None
        The override file the entry is read from (None for one built in Python).
    role : str | None
        The role it is keyed by in that file.
    """

    reject: tuple[int, ...]
    keep: tuple[int, ...]
    file: str | None = None
    role: str | None = None

    def check_components(self, n_components: int) -> None:
        """Check the indices against an ICA of ``n_components`` components.

        Raises
        ------
        InputError
            Naming the file and the role, when an index is not one of the ICA's components or
            a component is both rejected and kept.
        """
        where = f"{self.role}: " if self.role else ""
        absent = sorted({i for i in self.reject + self.keep
                         if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n_components})
        if absent:
            raise InputError(self.file, f"{where}no component {', '.join(map(str, absent))} in this recording's "
                                        f"ICA, which has {n_components} (0 to {n_components - 1})")
        both = sorted(set(self.reject) & set(self.keep))
        if both:
            raise InputError(self.file, f"{where}component {', '.join(map(str, both))} is both rejected and kept")

    def as_record(self) -> dict[str, Any]:
        """The entry for the QC record: ``{file, role, reject, keep}``."""
        return {"file": self.file, "role": self.role, "reject": list(self.reject), "keep": list(self.keep)}


@dataclass(frozen=True)
class Recording:
    """One recording of a participant: its EEG file and, for the task conditions, its robot log.

    Parameters
    ----------
    role : str
        One of :data:`ROLES`.
    eeg, robot : Path | None
        Absolute paths of the EEG recording and the MCAP robot log.
    ica_override : ComponentOverride | None
        This recording's entry of the participant's ICA override file, if it has one.
    """

    role: str
    eeg: Path | None
    robot: Path | None
    ica_override: ComponentOverride | None = None


@dataclass(frozen=True)
class Participant:
    """A participant and their recordings by role.

    Parameters
    ----------
    id : str
        The BIDS label without ``sub-`` (letters and digits).
    recordings : dict of str to Recording
        By role; a role the participant lacks is absent.
    exclude : str | None
        Why the participant is left out, or None when included.
    ica_override : Path | None
        The ICA override file; its entries are on the recordings (``Recording.ica_override``).
    """

    id: str
    recordings: dict[str, Recording]
    exclude: str | None
    ica_override: Path | None

    @property
    def missing_roles(self) -> tuple[str, ...]:
        """The roles of :data:`ROLES` this participant has no recording for."""
        return tuple(role for role in ROLES if role not in self.recordings)


@dataclass(frozen=True)
class Simulation:
    """The ``simulate:`` block: the bundled simulator generates the dataset when it is missing."""

    preset: str
    seed: int


@dataclass(frozen=True)
class Manifest:
    """A validated manifest; every path in it is absolute.

    Parameters
    ----------
    path : Path
        The manifest file.
    root, derivatives : Path
        The dataset folder and the folder outputs go under (``<derivatives>/neuroadapt``).
    participants : tuple of Participant
        In the manifest's order.
    simulate : Simulation | None
        How to generate the data, for a simulated dataset.
    parameters : Parameters
        The study's values with the manifest's overrides.
    questionnaire : Path | None
        The questionnaire table.
    """

    path: Path
    root: Path
    derivatives: Path
    participants: tuple[Participant, ...]
    simulate: Simulation | None
    parameters: Parameters
    questionnaire: Path | None

    def recordings(self, include_excluded: bool = False) -> Iterator[tuple[Participant, Recording]]:
        """Yield ``(participant, recording)`` pairs in manifest and role order.

        Parameters
        ----------
        include_excluded : bool
            Also yield the recordings of excluded participants.
        """
        for participant in self.participants:
            if participant.exclude is not None and not include_excluded:
                continue
            for role in ROLES:
                if role in participant.recordings:
                    yield participant, participant.recordings[role]

    def input_files(self) -> list[Path]:
        """Every data file the manifest lists (EEG, robot logs, questionnaire), excluded participants too."""
        files = [path for _, rec in self.recordings(include_excluded=True)
                 for path in (rec.eeg, rec.robot) if path is not None]
        if self.questionnaire is not None:
            files.append(self.questionnaire)
        return files

    def missing_files(self) -> list[Path]:
        """The listed data files that do not exist (yet): for a simulated dataset, what is to be generated."""
        return [path for path in self.input_files() if not path.exists()]


class ManifestError(InputError):
    """A manifest with one or more problems; ``problems`` lists them, one line each."""

    def __init__(self, path: str | PathLike, problems: list[str]) -> None:
        self.problems = tuple(problems)
        count = f"{len(problems)} problem{'s' if len(problems) != 1 else ''}"
        super().__init__(path, f"{count} in the manifest:\n" + "\n".join(f"  - {line}" for line in problems))


# --- YAML with line numbers -------------------------------------------------------------------


class _Mapping(dict):
    """A YAML mapping that remembers the line of each key and any repeated keys."""

    line: int
    key_lines: dict[Any, int]
    repeated: list[tuple[Any, int]]


class _Sequence(list):
    """A YAML sequence that remembers the line of each item."""

    line: int
    item_lines: list[int]


class _LineLoader(yaml.SafeLoader):
    """PyYAML's safe loader, keeping line numbers (1-based) for the error messages."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> _Mapping:
    loader.flatten_mapping(node)
    mapping = _Mapping()
    mapping.line, mapping.key_lines, mapping.repeated = node.start_mark.line + 1, {}, []
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        line = key_node.start_mark.line + 1
        if key in mapping:
            mapping.repeated.append((key, line))
        mapping[key] = loader.construct_object(value_node, deep=True)
        mapping.key_lines[key] = line
    return mapping


def _construct_sequence(loader: _LineLoader, node: yaml.SequenceNode) -> _Sequence:
    sequence = _Sequence(loader.construct_object(child, deep=True) for child in node.value)
    sequence.line = node.start_mark.line + 1
    sequence.item_lines = [child.start_mark.line + 1 for child in node.value]
    return sequence


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def _read_yaml(path: Path, what: str = "manifest") -> Any:
    """Parse a YAML (or JSON) file with :class:`_LineLoader`; ``what`` the file is goes in the messages."""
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


# --- validation -------------------------------------------------------------------------------


def _type_name(value: Any) -> str:
    if value is None:
        return "nothing"
    return {bool: "true/false", int: "a whole number", float: "a number", str: "text",
            _Mapping: "a mapping", _Sequence: "a list"}.get(type(value), type(value).__name__)


class _Checker:
    """Walks a parsed manifest, building the :class:`Manifest` and collecting every problem."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.problems: list[str] = []

    def problem(self, keypath: str, message: str, line: int | None = None) -> None:
        where = f"{keypath} (line {line})" if line else keypath
        self.problems.append(f"{where}: {message}")

    # generic checks

    def mapping(self, value: Any, keypath: str, allowed: typing.Sequence[str], line: int | None,
                required: typing.Sequence[str] = ()) -> _Mapping | None:
        """Check that ``value`` is a mapping with known keys; report unknown, repeated and missing ones."""
        if not isinstance(value, dict):
            self.problem(keypath, f"must be a mapping with the keys {', '.join(allowed)}, not {_type_name(value)}",
                         line)
            return None
        for key, key_line in value.repeated:
            self.problem(_join(keypath, key), "this key is given twice (the later value would win)", key_line)
        for key in value:
            if key not in allowed:
                self.problem(_join(keypath, key), _unknown_key(key, allowed), value.key_lines[key])
        for key in required:
            if value.get(key) is None:
                self.problem(_join(keypath, key), "required key is missing or empty", value.line)
        return value

    def text(self, value: Any, keypath: str, line: int | None) -> str | None:
        if isinstance(value, str) and value.strip():
            return value
        self.problem(keypath, f"must be non-empty text, not {_type_name(value)}", line)
        return None

    def relative_path(self, value: Any, keypath: str, base: Path, line: int | None) -> Path | None:
        text = self.text(value, keypath, line)
        return None if text is None else (base / Path(text).expanduser()).resolve()

    def existing_file(self, path: Path, keypath: str, line: int | None, may_be_generated: bool) -> None:
        if path.is_dir():
            self.problem(keypath, f"is a folder, not a file: {path}", line)
        elif not path.exists() and not may_be_generated:
            self.problem(keypath, f"file not found: {path}", line)

    # the blocks of a manifest

    def check(self, data: Any) -> Manifest | None:
        if data is None:
            raise InputError(self.path, "the manifest is empty")
        top = self.mapping(data, "<top level>", _TOP_KEYS, 1, required=("dataset", "participants"))
        if top is None:
            raise ManifestError(self.path, self.problems)
        # A simulate block, even a faulty one, means the data files may not exist yet.
        simulated = "simulate" in top
        simulate = self.simulate(top["simulate"], top.key_lines["simulate"]) if simulated else None
        root, derivatives = self.dataset(top.get("dataset"), top.key_lines.get("dataset"), simulated)
        participants = self.participants(top.get("participants"), top.key_lines.get("participants"), root,
                                         simulated)
        questionnaire = None
        if top.get("questionnaire") is not None and root is not None:
            line = top.key_lines["questionnaire"]
            questionnaire = self.relative_path(top["questionnaire"], "questionnaire", root, line)
            if questionnaire is not None:
                self.existing_file(questionnaire, "questionnaire", line, simulated)
        parameters = self.parameters(top.get("parameters"), top.key_lines.get("parameters"))
        if self.problems:
            return None
        return Manifest(path=self.path.resolve(), root=root, derivatives=derivatives,
                        participants=tuple(participants), simulate=simulate, parameters=parameters,
                        questionnaire=questionnaire)

    def simulate(self, value: Any, line: int) -> Simulation | None:
        block = self.mapping(value, "simulate", _SIMULATE_KEYS, line, required=("preset",))
        if block is None:
            return None
        preset = block.get("preset")
        if preset is not None and preset not in SIMULATION_PRESETS:
            self.problem("simulate.preset", f"unknown preset {preset!r}: choose one of {', '.join(SIMULATION_PRESETS)}",
                         block.key_lines["preset"])
            preset = None
        seed = block.get("seed", DEFAULT_SIMULATION_SEED)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            self.problem("simulate.seed", f"must be a whole number ≥ 0, not {seed!r}", block.key_lines["seed"])
            seed = None
        return None if preset is None or seed is None else Simulation(preset=preset, seed=seed)

    def dataset(self, value: Any, line: int | None, simulated: bool) -> tuple[Path | None, Path | None]:
        if value is None:  # reported as a missing required key
            return None, None
        block = self.mapping(value, "dataset", _DATASET_KEYS, line, required=("root",))
        if block is None or block.get("root") is None:
            return None, None
        base = self.path.resolve().parent
        root = self.relative_path(block["root"], "dataset.root", base, block.key_lines["root"])
        if root is None:
            return None, None
        if root.exists() and not root.is_dir():
            self.problem("dataset.root", f"is a file, not a folder: {root}", block.key_lines["root"])
        elif not root.exists() and not simulated:
            self.problem("dataset.root", f"folder not found: {root}", block.key_lines["root"])
        derivatives = root / "derivatives"
        if block.get("derivatives") is not None:
            derivatives = self.relative_path(block["derivatives"], "dataset.derivatives", base,
                                             block.key_lines["derivatives"])
            if derivatives is not None and derivatives.exists() and not derivatives.is_dir():
                self.problem("dataset.derivatives", f"is a file, not a folder: {derivatives}",
                             block.key_lines["derivatives"])
        return root, derivatives

    def participants(self, value: Any, line: int | None, root: Path | None, simulated: bool) -> list[Participant]:
        if value is None:
            return []
        if not isinstance(value, list) or not value:
            self.problem("participants", f"must be a non-empty list of participants, not {_type_name(value)}", line)
            return []
        participants, first_seen = [], {}
        for index, (item, item_line) in enumerate(zip(value, value.item_lines)):
            keypath = f"participants[{index}]"
            participant = self.participant(item, keypath, item_line, root, simulated)
            if participant is None:
                continue
            if participant.id in first_seen:
                self.problem(f"{keypath}.id", f"duplicate id {participant.id!r} (also {first_seen[participant.id]})",
                             item.key_lines["id"])
            else:
                first_seen[participant.id] = keypath
            participants.append(participant)
        return participants

    def participant(self, value: Any, keypath: str, line: int, root: Path | None,
                    simulated: bool) -> Participant | None:
        block = self.mapping(value, keypath, _PARTICIPANT_KEYS, line, required=("id", "recordings"))
        if block is None:
            return None
        ident = self.participant_id(block.get("id"), f"{keypath}.id", block.key_lines.get("id"))
        exclude = None
        if "exclude" in block:
            exclude = self.text(block["exclude"], f"{keypath}.exclude", block.key_lines["exclude"])
        # An excluded participant's files may be missing: that is often why they are excluded.
        may_be_missing = simulated or "exclude" in block
        recordings = self.recordings(block.get("recordings"), f"{keypath}.recordings",
                                     block.key_lines.get("recordings"), root, may_be_missing)
        ica_override = None
        if block.get("ica_override") is not None and root is not None:
            override_path, override_line = f"{keypath}.ica_override", block.key_lines["ica_override"]
            ica_override = self.relative_path(block["ica_override"], override_path, root, override_line)
            if ica_override is not None:
                self.existing_file(ica_override, override_path, override_line, may_be_generated=False)
            if ica_override is not None and ica_override.is_file() and recordings is not None:
                entries = self.ica_override(ica_override, override_path, override_line, recordings)
                recordings = {role: replace(recording, ica_override=entries.get(role))
                              for role, recording in recordings.items()}
        if ident is None or recordings is None:
            return None
        return Participant(id=ident, recordings=recordings, exclude=exclude, ica_override=ica_override)

    def ica_override(self, path: Path, keypath: str, line: int,
                     recordings: dict[str, Recording]) -> dict[str, ComponentOverride]:
        """Read and check an ICA override file; report its problems under ``keypath``, each naming the file."""
        try:
            content = _read_yaml(path, "ICA override")
        except InputError as err:
            self.problem(keypath, f"{path}: {err.problem}", line)
            return {}
        in_file = _Checker(path)
        entries = in_file.component_overrides(content, recordings)
        for problem in in_file.problems:
            self.problem(keypath, f"{path}: {problem}", line)
        return entries

    def component_overrides(self, content: Any, recordings: dict[str, Recording]) -> dict[str, ComponentOverride]:
        """Check the content of an ICA override file (this checker's file): its entries by role."""
        if isinstance(content, dict) and set(content) & set(_OVERRIDE_KEYS):
            flat = next(key for key in content if key in _OVERRIDE_KEYS)
            self.problem(flat, "a flat reject/keep list would apply the same component indices to every recording, "
                         "but each recording has its own ICA: key the entries by role "
                         f"({', '.join(ROLES)}), e.g. closedloop: {{reject: [3]}}", content.key_lines[flat])
            return {}
        block = self.mapping(content, "<top level>", ROLES, 1)
        if block is None:
            return {}
        entries = {}
        for role in (role for role in ROLES if role in block):
            if role not in recordings:
                self.problem(role, f"the participant has no {role} recording (only {', '.join(recordings)})",
                             block.key_lines[role])
                continue
            entry = self.component_override(block[role], role, block.key_lines[role])
            if entry is not None:
                entries[role] = entry
        return entries

    def component_override(self, value: Any, role: str, line: int) -> ComponentOverride | None:
        """Check one role's ``{reject: [...], keep: [...]}`` entry of an ICA override file."""
        known_problems = len(self.problems)
        block = self.mapping(value, role, _OVERRIDE_KEYS, line)
        if block is None:
            return None
        indices: dict[str, set[int]] = {}
        for key in _OVERRIDE_KEYS:
            items, keypath = block.get(key), f"{role}.{key}"
            if items is None:  # absent, or given with nothing after the colon
                indices[key] = set()
                continue
            if not isinstance(items, list):
                self.problem(keypath, f"must be a list of component indices such as [1, 3], not "
                             f"{_type_name(items)} ({items!r})", block.key_lines[key])
                continue
            for i, (item, item_line) in enumerate(zip(items, items.item_lines)):
                if isinstance(item, bool) or not isinstance(item, int) or item < 0:
                    self.problem(f"{keypath}[{i}]", f"must be a component index (a whole number ≥ 0), not "
                                 f"{item!r}", item_line)
            indices[key] = {item for item in items if isinstance(item, int) and not isinstance(item, bool)}
        both = sorted(indices.get("reject", set()) & indices.get("keep", set()))
        if both:
            self.problem(role, f"component {', '.join(map(str, both))} is both rejected and kept", line)
        if len(self.problems) > known_problems:
            return None
        return ComponentOverride(reject=tuple(sorted(indices["reject"])), keep=tuple(sorted(indices["keep"])),
                                 file=str(self.path), role=role)

    def participant_id(self, value: Any, keypath: str, line: int | None) -> str | None:
        if value is None:
            return None
        if isinstance(value, int) and not isinstance(value, bool):
            self.problem(keypath, f"must be quoted text, e.g. id: \"{value:02d}\" (YAML reads a bare {value} as a "
                         "number and drops leading zeros)", line)
            return None
        if not isinstance(value, str) or not _ID_PATTERN.fullmatch(value):
            self.problem(keypath, f"{value!r} is not a BIDS label: use letters and digits only, without 'sub-'",
                         line)
            return None
        return value

    def recordings(self, value: Any, keypath: str, line: int | None, root: Path | None,
                   may_be_missing: bool) -> dict[str, Recording] | None:
        if value is None:
            return None
        block = self.mapping(value, keypath, ROLES, line)
        if block is None:
            return None
        if not block:
            self.problem(keypath, f"lists no recordings: give at least one of {', '.join(ROLES)}", line)
            return None
        recordings = {}
        for role in (role for role in ROLES if role in block):
            role_path = f"{keypath}.{role}"
            files = self.mapping(block[role], role_path, _RECORDING_KEYS, block.key_lines[role])
            if files is None:
                continue
            if not files:
                self.problem(role_path, "names no file: give eeg (and robot for a task condition)",
                             block.key_lines[role])
                continue
            paths = {}
            for kind in _RECORDING_KEYS:
                if kind not in files or root is None:
                    paths[kind] = None
                    continue
                file_path = f"{role_path}.{kind}"
                paths[kind] = self.relative_path(files[kind], file_path, root, files.key_lines[kind])
                if paths[kind] is not None:
                    self.existing_file(paths[kind], file_path, files.key_lines[kind], may_be_missing)
            recordings[role] = Recording(role=role, eeg=paths["eeg"], robot=paths["robot"])
        return recordings

    def parameters(self, value: Any, line: int | None) -> Parameters:
        if value is None:
            return Parameters()
        block = self.mapping(value, "parameters", section_names(), line)
        if block is None:
            return Parameters()
        defaults = Parameters()
        hints = typing.get_type_hints(Parameters)
        cleaned: dict[str, Any] = {}
        for section in (name for name in block if name in section_names()):
            keypath, section_line = f"parameters.{section}", block.key_lines[section]
            default = getattr(defaults, section)
            if is_dataclass(default):
                entries = self.mapping(block[section], keypath, field_names(section), section_line)
                if entries is None:
                    continue
                field_hints = typing.get_type_hints(type(default))
                checked = {name: self.parameter_value(entries[name], field_hints[name], _join(keypath, name),
                                                      entries.key_lines[name])
                           for name in entries if name in field_hints}
                cleaned[section] = {name: None if value is _NULL else value
                                    for name, value in checked.items() if value is not None}
            else:
                checked = self.parameter_value(block[section], hints[section], keypath, section_line)
                if checked is not None:
                    cleaned[section] = checked
        for name, edges in (block["bands"].items() if isinstance(block.get("bands"), dict) else ()):
            if _is_number_pair(edges) and edges[0] >= edges[1]:
                self.problem(f"parameters.bands.{name}", f"lower edge {edges[0]} Hz must be below upper edge "
                             f"{edges[1]} Hz", block["bands"].key_lines[name])
        return parameters_from_mapping(cleaned)

    def parameter_value(self, value: Any, hint: Any, keypath: str, line: int) -> Any:
        """Check ``value`` against a field's type hint; return it converted, or None after a problem."""
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin in (typing.Union, types.UnionType) and type(None) in args and len(args) == 2:
            if value is None:  # an optional parameter switched off (YAML null)
                return _NULL
            return self.parameter_value(value, next(a for a in args if a is not type(None)), keypath, line)
        if hint is float and isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        if hint in (int, str, bool) and type(value) is hint:
            return value
        if origin is dict and isinstance(value, dict):
            items = {key: self.parameter_value(item, args[1], _join(keypath, key), value.key_lines[key])
                     for key, item in value.items()}
            return None if any(item is None for item in items.values()) else items
        if origin is tuple and isinstance(value, list) and len(value) == len(args):
            items = [self.parameter_value(item, arg, f"{keypath}[{i}]", line) for i, (item, arg)
                     in enumerate(zip(value, args))]
            return None if any(item is None for item in items) else tuple(items)
        if origin is tuple:
            expected = f"a list of {len(args)} numbers"
        elif origin is dict:
            expected = "a mapping"
        elif hint in (int, float, str, bool):
            expected = _type_name(hint())
        else:
            raise TypeError(f"{keypath}: parameters of type {hint} are not supported by the manifest")
        self.problem(keypath, f"must be {expected}, not {_type_name(value)} ({value!r})", line)
        return None


#: What :meth:`_Checker.parameter_value` returns for an optional parameter given as null
#: (None there means a problem was reported).
_NULL = object()


def _is_number_pair(value: Any) -> bool:
    return (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value))


def _join(keypath: str, key: Any) -> str:
    return str(key) if keypath == "<top level>" else f"{keypath}.{key}"


def _unknown_key(key: Any, allowed: typing.Sequence[str]) -> str:
    guess = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
    hint = f"did you mean {guess[0]!r}?" if guess else f"valid keys: {', '.join(allowed)}"
    return f"unknown key {key!r} ({hint})"


# --- public functions -------------------------------------------------------------------------


def load_manifest(path: str | PathLike) -> Manifest:
    """Read and validate a manifest.

    Parameters
    ----------
    path : path-like
        The YAML file. Paths inside it are relative to its folder (``dataset``) or to the
        dataset root (recordings, ``questionnaire``, ``ica_override``).

    Returns
    -------
    Manifest
        With absolute paths and the parameters merged over the study's defaults.

    Raises
    ------
    InputError
        When the file cannot be read or is not valid YAML (with the line).
    ManifestError
        Listing every problem at once, each with its key path and line: unknown keys (with
        the nearest valid one), wrong types, duplicate or non-BIDS participant ids, missing
        files (with the resolved path; allowed when a ``simulate:`` block will generate them),
        and in an ICA override file: a flat (not role-keyed) form, unknown roles, roles the
        participant has no recording for, indices that are not whole numbers ≥ 0, a
        component both rejected and kept (each naming the file and the place in it).
    """
    path = Path(path)
    checker = _Checker(path)
    manifest = checker.check(_read_yaml(path))
    if manifest is None:
        raise ManifestError(path, checker.problems)
    return manifest


def describe_manifest(manifest: Manifest) -> str:
    """Say in a few lines what the manifest will process and what is still to be generated."""
    included = [p for p in manifest.participants if p.exclude is None]
    lines = [
        f"Manifest:      {manifest.path}",
        f"Dataset:       {manifest.root}",
        f"Derivatives:   {manifest.derivatives}",
        f"Participants:  {len(manifest.participants)} ({len(included)} included, "
        f"{len(manifest.participants) - len(included)} excluded)",
    ]
    for participant in manifest.participants:
        if participant.exclude is not None:
            lines.append(f"  sub-{participant.id}: excluded: {participant.exclude}")
            continue
        roles = [role + (" (+ robot log)" if rec.robot is not None else "") + ("" if rec.eeg is not None else
                 " (no EEG)") for role, rec in participant.recordings.items()]
        missing = f"; no {', '.join(participant.missing_roles)} recording" if participant.missing_roles else ""
        overridden = [role for role, rec in participant.recordings.items() if rec.ica_override is not None]
        override = f"; ICA override for {', '.join(overridden)}" if overridden else ""
        lines.append(f"  sub-{participant.id}: {', '.join(roles)}{missing}{override}")
    pairs = list(manifest.recordings())
    n_eeg = sum(rec.eeg is not None for _, rec in pairs)
    n_robot = sum(rec.robot is not None for _, rec in pairs)
    lines.append(f"Recordings:    {n_eeg} EEG, {n_robot} robot logs (of included participants)")
    lines.append(f"Questionnaire: {manifest.questionnaire or 'none'}")
    overrides = _parameter_overrides(manifest.parameters)
    lines.append("Parameters:    the study's defaults" if not overrides else
                 "Parameters:    the study's defaults, except " + "; ".join(overrides))
    missing_files = manifest.missing_files()
    if manifest.simulate is not None:
        sim = f"the bundled simulator (preset {manifest.simulate.preset}, seed {manifest.simulate.seed})"
        if missing_files:
            lines.append(f"To generate:   {len(missing_files)} of {len(manifest.input_files())} input files are "
                         f"missing ({_whose(manifest, missing_files)}); `snakemake` or `neuroadapt run` will "
                         f"simulate them with {sim}")
        else:
            lines.append(f"Simulated:     all {len(manifest.input_files())} input files exist (made by {sim})")
    elif missing_files:  # only excluded participants' files can be missing here
        lines.append(f"Missing:       {len(missing_files)} files of excluded participants (not processed)")
    return "\n".join(lines)


def _whose(manifest: Manifest, files: list[Path]) -> str:
    """Which participants (and whether the questionnaire) the given files belong to, in words."""
    missing = set(files)
    ids = [participant.id for participant in manifest.participants
           if any({rec.eeg, rec.robot} & missing for rec in participant.recordings.values())]
    parts = [f"sub-{', sub-'.join(ids)}"] if ids else []
    if manifest.questionnaire in missing:
        parts.append("the questionnaire")
    return " and ".join(parts)


def _parameter_overrides(params: Parameters) -> list[str]:
    """``section.field = value (default …)`` for every parameter that differs from the study's value."""
    defaults, changes = Parameters(), []
    for section in fields(Parameters):
        value, default = getattr(params, section.name), getattr(defaults, section.name)
        if is_dataclass(value):
            changes += [f"{section.name}.{f.name} = {getattr(value, f.name)!r} (study: {getattr(default, f.name)!r})"
                        for f in fields(value) if getattr(value, f.name) != getattr(default, f.name)]
        elif value != default:
            changes.append(f"{section.name} = {value!r} (study: {default!r})")
    return changes
