"""Every table the workflow writes, defined once: its columns' names, descriptions and units.

A BIDS derivative dataset describes the columns of each TSV in a JSON sidecar
beside it (``psd.tsv`` → ``psd.json``; ``…_beh.tsv.gz`` → ``…_beh.json``):
``{column: {"Description": …, "Units": …, "Levels": {…}}}``. The writers call
:func:`write_table`, which writes the TSV in the table's column order and its
sidecar from the same :class:`Table`, so a column's name, meaning and unit are
spelled here and nowhere else. Units are written as BIDS recommends (SI, CMIXF-12
spelling: ``V^2/Hz``, ``m/s^2``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import pandas as pd

from pipeline.io.atomic import write_json, write_tsv


@dataclass(frozen=True)
class Column:
    """One column of a table.

    Attributes
    ----------
    name : str
        The column's header; with ``numbered``, its stem (``state`` for ``state_1, state_2, …``).
    description : str
        What it holds.
    units : str | None
        Its unit (None: a label, a count or a ratio without one).
    levels : tuple of (str, str)
        The values a categorical column takes, each with its meaning (empty: any).
    level : bool
        Whether it identifies a row (a factor level) rather than holding a measured value.
    numbered : bool
        Whether it stands for the columns ``<name>_1 … <name>_n`` (as many as the data have).
    optional : bool
        Whether a table may lack it.
    """

    name: str
    description: str
    units: str | None = None
    levels: tuple[tuple[str, str], ...] = ()
    level: bool = False
    numbered: bool = False
    optional: bool = False

    def matches(self, header: str) -> bool:
        """Whether ``header`` is this column (or one of its numbered columns)."""
        if self.numbered:
            return re.fullmatch(rf"{re.escape(self.name)}_[1-9][0-9]*", header) is not None
        return header == self.name

    def sidecar_entry(self) -> dict:
        """The column's entry of a BIDS TSV sidecar."""
        entry: dict = {"Description": self.description}
        if self.units is not None:
            entry["Units"] = self.units
        if self.levels:
            entry["Levels"] = dict(self.levels)
        return entry


@dataclass(frozen=True)
class Table:
    """A table's columns, in the order the TSV has them.

    Attributes
    ----------
    name : str
        What the table is (used in messages).
    columns : tuple of Column
        Its columns; a ``numbered`` one takes as many places as the data have.
    """

    name: str
    columns: tuple[Column, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The headers of the columns that are not numbered, in order."""
        return tuple(column.name for column in self.columns if not column.numbered)

    @property
    def level_names(self) -> tuple[str, ...]:
        """The headers of the columns that identify a row."""
        return tuple(column.name for column in self.columns if column.level)

    @property
    def value_names(self) -> tuple[str, ...]:
        """The headers of the columns that hold values (numbered ones left out)."""
        return tuple(column.name for column in self.columns if not column.level and not column.numbered)

    def order(self, headers: Sequence[str]) -> list[str]:
        """``headers`` in the table's order, refused when one is not the table's or one is missing.

        Raises
        ------
        ValueError
            When a header is none of the table's columns, or a column that is not numbered is absent.
        """
        headers = list(headers)
        unknown = [header for header in headers if not any(column.matches(header) for column in self.columns)]
        if unknown:
            raise ValueError(f"{self.name}: columns {unknown} are not among the table's {list(self.names)}")
        missing = [column.name for column in self.columns
                   if not column.numbered and not column.optional and column.name not in headers]
        if missing:
            raise ValueError(f"{self.name}: columns {missing} are missing")
        ordered = []
        for column in self.columns:
            found = [header for header in headers if column.matches(header)]
            if column.numbered:
                found.sort(key=lambda header: int(header.rsplit("_", 1)[1]))
            ordered += found
        return ordered

    def sidecar(self, headers: Sequence[str]) -> dict:
        """The BIDS sidecar of a TSV with these headers: each column's description, units and levels."""
        return {header: next(column for column in self.columns if column.matches(header)).sidecar_entry()
                for header in self.order(headers)}

    def empty(self) -> pd.DataFrame:
        """A table with the columns (not the optional or numbered ones) and no row."""
        return pd.DataFrame(columns=[column.name for column in self.columns
                                     if not column.numbered and not column.optional])


def sidecar_path(tsv: str | PathLike) -> Path:
    """The JSON sidecar of a TSV: its name with ``.json`` for ``.tsv`` or ``.tsv.gz``."""
    tsv = Path(tsv)
    for ending in (".tsv.gz", ".tsv"):
        if tsv.name.endswith(ending):
            return tsv.with_name(tsv.name[:-len(ending)] + ".json")
    raise ValueError(f"{tsv} is not a TSV")


def write_table(path: str | PathLike, frame: pd.DataFrame, table: Table) -> None:
    """Write ``frame`` as the TSV ``path`` in ``table``'s column order, and its sidecar beside it.

    Raises
    ------
    ValueError
        When the frame's columns are not the table's (a programming error, not an input's).
    """
    columns = table.order(frame.columns)
    write_tsv(path, frame[columns])
    write_json(sidecar_path(path), table.sidecar(columns))


# --- the columns every table shares --------------------------------------------------------------

_PARTICIPANT = Column("participant", "Participant label (the BIDS sub- label)", level=True)
_CONDITION = Column("condition", "The recording's role, the condition it was recorded in", level=True,
                    levels=(("openloop", "open loop: the admittance's sigma thresholds drawn per trial"),
                            ("closedloop", "closed loop: the agent sets the thresholds from the EEG")))
_SEGMENT = Column("segment", "Part of the session the row is of: T1 … Tn, n = parameters.epochs.n_segments "
                             "(the study's thirds: T1, T2, T3)", level=True)
_CHANNEL = Column("channel", "EEG channel (10-20 name)", level=True)
_MEASURE_LEVELS = (("force", "magnitude of the human's force on the end effector, N"),
                   ("acceleration", "magnitude of the end effector's acceleration, m/s^2"))

# --- per recording -----------------------------------------------------------------------------

SPECTRA = Table("spectra (…_psd.tsv)", (
    _PARTICIPANT, _CONDITION, _SEGMENT, _CHANNEL,
    Column("freq", "Frequency of the bin", "Hz", level=True),
    Column("n_epochs", "Epochs of the third the spectrum is the mean of"),
    Column("psd", "Power spectral density of the third's epochs, mean over epochs", "V^2/Hz"),
    Column("baseline_psd", "Power spectral density of the eyes-open baseline's windows of the epochs' length",
           "V^2/Hz"),
    Column("power_db", "Power relative to the eyes-open baseline: 10 log10(psd / baseline_psd)", "dB"),
))
"""A recording's spectra per third, before and after normalisation by the baseline (the psd stage)."""

BEHAVIOUR = Table("behaviour per third", (
    _PARTICIPANT, _CONDITION, _SEGMENT,
    Column("measure", "What the value is the mean of", level=True, levels=_MEASURE_LEVELS),
    Column("value", "Mean of the measure over the third's robot-log samples (force N, acceleration m/s^2)"),
    Column("n_samples", "Robot-log samples of the third"),
))
"""Force and acceleration per third, from the robot log (the behaviour stage, and ``group/behaviour.tsv``)."""

BEHAVIOUR_SAMPLES = Table("behaviour per sample", (
    _PARTICIPANT, _CONDITION, _SEGMENT,
    Column("t", "Time of the robot-log sample on the session's shared clock", "s"),
    Column("force", "Magnitude of the human's force on the end effector", "N"),
    Column("acceleration", "Magnitude of the end effector's acceleration", "m/s^2"),
))
"""Every robot-log sample inside the session's span, with its third."""

# --- group --------------------------------------------------------------------------------------

BANDPOWER = Table("band power (group/bandpower.tsv)", (
    _PARTICIPANT, _CONDITION, _SEGMENT,
    Column("band", "Frequency band (the manifest's parameters.bands)", level=True),
    _CHANNEL,
    Column("power_db", "Band power relative to the eyes-open baseline (parameters.psd.band_average says how the "
                       "band's bins are averaged)", "dB"),
))
"""Baseline-normalised band power per participant, condition, third, band and channel."""

DIPOLES = Table("dipoles (group/dipoles.tsv)", (
    _PARTICIPANT, _CONDITION,
    Column("ic", "Index of the kept ICA component (0-based, as in the recording's ICA file)", level=True),
    Column("x", "Dipole position, MNI x (left to right)", "mm"),
    Column("y", "Dipole position, MNI y (posterior to anterior)", "mm"),
    Column("z", "Dipole position, MNI z (inferior to superior)", "mm"),
    Column("tal_x", "Dipole position in Talairach space (Lancaster's transform of MNI), x", "mm"),
    Column("tal_y", "Dipole position in Talairach space, y", "mm"),
    Column("tal_z", "Dipole position in Talairach space, z", "mm"),
    Column("rv", "Residual variance of the fit: the share of the component's map the dipole does not explain"),
    Column("in_acc", "Whether the dipole lies in the anterior cingulate cortex (Talairach atlas)",
           levels=(("True", "in the anterior cingulate"), ("False", "elsewhere"))),
))
"""One equivalent dipole per kept ICA component of every task recording."""

RL_TRIALS = Table("closed-loop trials (group/rl.tsv)", (
    _PARTICIPANT,
    Column("t", "When the agent's update was made, on the session's clock", "s", optional=True),
    Column("trial", "Trial of the closed-loop session (1-based)", level=True),
    Column("state", "The agent's state before the trial: the numbered entries of its state vector",
           numbered=True),
    Column("action", "The agent's action: the upper admittance threshold sigma_1 it set for the trial"),
    Column("r_prime", "Reward term of the trial's task performance"),
    Column("r_cnn", "Reward term of the DeepConvNet's conflict reading of the trial's EEG"),
    Column("reward", "The trial's reward"),
    Column("actor_loss", "The actor's loss at the update (n/a before the first)"),
    Column("critic_loss", "The critic's loss at the update (n/a before the first)"),
    Column("conflict_class", "The DeepConvNet's conflict class of the trial",
           levels=(("0", "no conflict"), ("1", "slow conflict"), ("2", "sudden conflict"))),
))
"""Every participant's closed-loop ``/rl/trial`` rows."""

EXCLUSIONS = Table("exclusions (group/exclusions.tsv)", (
    _PARTICIPANT,
    Column("condition", "The recording's role, or 'all' for an exclusion in the manifest", level=True),
    Column("scope", "What the row leaves out", level=True,
           levels=(("all", "the participant (excluded in the manifest)"),
                   ("eeg", "the recording, from the EEG analyses"),
                   ("behaviour", "the recording's robot log, from the behaviour analyses"))),
    Column("stage", "Where it happened (a workflow stage, or 'manifest')"),
    Column("status", "Why", levels=(
        ("excluded", "excluded by the manifest"),
        ("failed", "the stage refused an input (neuroadapt run exits 1)"),
        ("unusable", "screening judged the recording worthless, or an eyes-open baseline it needs, or the "
                     "cleaning left a third of it without epochs (the data's, not a fault)"),
        ("missing", "the manifest lists no robot log for the task recording (its EEG is still analysed)"))),
    Column("reason", "The problem, in words"),
))
"""Who is left out of what, and why."""

STATS_KEYS = (
    Column("analysis", "The analysis the row belongs to", level=True),
    _CONDITION,
    Column("target", "What was tested: the channel (band power) or the measure (behaviour)", level=True),
)
"""The columns that say which test a row of the statistics' tables is of."""

ANOVA = Table("ANOVAs (group/stats/anova.tsv)", (
    *STATS_KEYS,
    Column("effect", "The effect (factor or interaction)", level=True),
    Column("df1", "Numerator degrees of freedom"),
    Column("df2", "Denominator degrees of freedom"),
    Column("F", "F statistic"),
    Column("p", "Uncorrected p-value"),
    Column("eps_gg", "Greenhouse-Geisser epsilon"),
    Column("p_gg", "Greenhouse-Geisser corrected p-value"),
    Column("np2", "Partial eta squared"),
    Column("n_units", "Units (participants, channels or samples) of the test"),
))
"""Every repeated-measures ANOVA of the study's Results."""

POSTHOC = Table("post-hoc comparisons (group/stats/posthoc.tsv)", (
    *STATS_KEYS,
    Column("by", "Level of the 'by' factor the comparison is within, or 'all'", level=True),
    Column("A", "First level compared", level=True),
    Column("B", "Second level compared", level=True),
    Column("n", "Units of the comparison"),
    Column("mean_A", "Mean of the first level (the unit of the dependent variable)"),
    Column("mean_B", "Mean of the second level"),
    Column("mean_diff", "mean_A - mean_B"),
    Column("se", "Standard error of the difference"),
    Column("t", "t statistic"),
    Column("df", "Degrees of freedom"),
    Column("p_lsd", "Fisher's LSD p-value (uncorrected)"),
    Column("p_holm", "Holm-corrected p-value"),
    Column("ci_low", "Lower end of the 95% confidence interval of the difference"),
    Column("ci_high", "Upper end of the 95% confidence interval of the difference"),
))
"""Every LSD comparison, with Holm's correction."""

DESCRIPTIVES = Table("descriptives (group/stats/descriptives.tsv)", (
    Column("analysis", "The analysis the row belongs to", level=True),
    _CONDITION,
    Column("target", "The band (band power at the channel) or the measure (behaviour)", level=True),
    _SEGMENT,
    Column("mean", "Mean over the units (dB for band power; N or m/s^2 for force or acceleration)"),
    Column("sem", "Standard error of the mean"),
    Column("n", "Units"),
    Column("unit", "What a unit is (participant)"),
))
"""Mean and SEM per condition, target and third."""

STATS_EXCLUDED = Table("left out of the statistics (group/stats/excluded.tsv)", (
    _PARTICIPANT,
    Column("condition", "The condition left out, or 'all'", level=True),
    Column("reason", "Why"),
))
"""Participants the statistics leave out, and why."""

DESCRIPTIONS = Table("desc- labels (descriptions.tsv)", (
    Column("desc_id", "A desc- label of the derivative dataset's file names", level=True),
    Column("description", "What a file with that label holds"),
))
"""The BIDS ``descriptions.tsv`` of the derivative dataset: each ``desc-`` label used."""
