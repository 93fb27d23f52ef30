"""The group's tidy tables, gathered from every participant's stage outputs.

What the Snakefile's group rules write (docs/design.md, "Files"): ``group/bandpower.tsv``,
``group/behaviour.tsv`` (+ the per-sample table), ``group/rl.tsv`` (the
closed loop's ``/rl/trial`` rows of every participant) and
``group/exclusions.tsv`` (who was left out of what, and why).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from os import PathLike
from pathlib import Path

import pandas as pd

from pipeline.config.parameters import Parameters
from pipeline.io.robot import read_robot_log
from pipeline.io.robot_log import RL_TOPIC
from pipeline.naming import names_from_path
from pipeline.stage_record import read_record
from pipeline.table_schemas import BANDPOWER, BEHAVIOUR, BEHAVIOUR_SAMPLES, EXCLUSIONS, RL_TRIALS, Table, write_table
from stats.group import collect_bandpower, collect_behaviour, collect_behaviour_samples

EXCLUSION_COLUMNS = EXCLUSIONS.names
"""``scope`` is ``all`` (excluded in the manifest), ``eeg`` (a recording left out of the EEG
analyses) or ``behaviour`` (a robot log left out of the behaviour); ``stage`` is where it
happened (``manifest`` for the manifest's exclusions); ``status`` is ``excluded`` (by the
manifest), ``failed`` (the stage refused an input), ``unusable`` (screening, an
eyes-open baseline that is either, or a third the cleaning left without epochs) or ``missing``
(a task recording without a robot log: no behaviour). Described, with units, in
:data:`pipeline.table_schemas.EXCLUSIONS`."""

#: Why a task recording without a robot log has no behaviour rows (its ``exclusions.tsv`` reason).
NO_ROBOT_LOG_REASON = ("the manifest lists no robot log for this task recording: its EEG is epoched from its "
                       "own markers alone, and it has no force or acceleration")


def run_group_tables(psd_tsvs: Iterable[str | PathLike], behaviour_tsvs: Iterable[str | PathLike],
                     sample_tsvs: Iterable[str | PathLike], *, bandpower_out: str | PathLike,
                     behaviour_out: str | PathLike, samples_out: str | PathLike, params: Parameters) -> None:
    """The ``group_tables`` stage: the per-recording spectra and behaviour gathered into the group tables.

    Parameters
    ----------
    psd_tsvs, behaviour_tsvs, sample_tsvs : iterable of path-like
        Outputs of the ``psd`` and ``behaviour`` stages.
    bandpower_out, behaviour_out, samples_out : path-like
        ``group/bandpower.tsv``, ``group/behaviour.tsv`` and the per-sample table.
    params : Parameters
        ``params.bands`` sets the bands, ``params.psd.band_average`` how a band's bins are averaged.
    """
    write_table(bandpower_out, collect_bandpower(psd_tsvs, params.bands, average=params.psd.band_average), BANDPOWER)
    write_table(behaviour_out, _or_empty(collect_behaviour(behaviour_tsvs), BEHAVIOUR), BEHAVIOUR)
    write_table(samples_out, _or_empty(collect_behaviour_samples(sample_tsvs), BEHAVIOUR_SAMPLES), BEHAVIOUR_SAMPLES)


def _or_empty(frame: pd.DataFrame, table: Table) -> pd.DataFrame:
    """``frame``, or the table's columns without rows when nothing was gathered."""
    return table.empty() if frame.empty and not len(frame.columns) else frame


def exclusions_table(manifest_exclusions: Mapping[str, str], records: Iterable[str | PathLike],
                     no_robot_log: Iterable[tuple[str, str]] = ()) -> pd.DataFrame:
    """Who is left out of what, and why: the manifest's exclusions, then every recording that is not ``ok``.

    Parameters
    ----------
    manifest_exclusions : mapping
        ``{participant: reason}`` from the manifest.
    records : iterable of path-like
        The per-recording stages' records (``…_desc-import_eeg.json``, ``…_desc-screen_eeg.json``,
        ``…_desc-clean_eeg.json``, ``…_desc-epochs_eeg.json``, ``…_desc-psd_eeg.json``,
        ``beh/…_desc-behaviour_beh.json``), earlier stages first: a recording gets one row, from
        the first of its records that is not ``ok`` (what follows it is skipped for the same
        reason), in the ``eeg`` or, for its robot log's behaviour (a ``…_beh.json`` record), the
        ``behaviour`` scope. A reason names the run's own files relative to the run's folder, so the
        table reads the same wherever the run lies.
    no_robot_log : iterable of (participant, condition)
        Task recordings the manifest gives no robot log: a ``behaviour`` row each, status ``missing``.

    Returns
    -------
    DataFrame
        :data:`EXCLUSION_COLUMNS`, one row per exclusion.

    Raises
    ------
    InputError
        When a record is unreadable or not a stage record.
    """
    rows = [{"participant": p, "condition": "all", "scope": "all", "stage": "manifest", "status": "excluded",
             "reason": reason} for p, reason in sorted(manifest_exclusions.items())]
    listed: set[tuple[str, str, str]] = set()
    for path in records:
        record = read_record(path)
        participant, condition = names_from_path(path)
        scope = "behaviour" if str(path).endswith("_beh.json") else "eeg"
        if record["status"] == "ok" or (participant, condition, scope) in listed:
            continue
        listed.add((participant, condition, scope))
        problem = record["problem"]
        run_folder = Path(path).resolve().parents[2]  # <run>/sub-XX/<datatype>/<record>
        rows.append({"participant": participant, "condition": condition, "scope": scope, "stage": problem["stage"],
                     "status": problem["status"], "reason": problem["reason"].replace(f"{run_folder}{os.sep}", "")})
    rows += [{"participant": participant, "condition": condition, "scope": "behaviour", "stage": "behaviour",
              "status": "missing", "reason": NO_ROBOT_LOG_REASON} for participant, condition in no_robot_log]
    return pd.DataFrame(rows, columns=list(EXCLUSION_COLUMNS))


def run_exclusions(manifest_exclusions: Mapping[str, str], records: Iterable[str | PathLike],
                   out_tsv: str | PathLike, *, no_robot_log: Iterable[tuple[str, str]] = ()) -> None:
    """The ``exclusions`` stage: ``group/exclusions.tsv`` (:func:`exclusions_table`, same parameters)."""
    write_table(out_tsv, exclusions_table(manifest_exclusions, records, no_robot_log=no_robot_log), EXCLUSIONS)


def rl_trials_table(robot_logs: Mapping[str, str | PathLike]) -> pd.DataFrame:
    """Every participant's closed-loop ``/rl/trial`` rows in one table (figure 8's input).

    Parameters
    ----------
    robot_logs : mapping
        ``{participant: closed-loop robot log}``.

    Returns
    -------
    DataFrame
        ``participant`` followed by the ``/rl/trial`` columns.
    """
    frames = [read_robot_log(path, topics=[RL_TOPIC]).rl_trials.assign(participant=participant)
              for participant, path in sorted(robot_logs.items())]
    frames = [frame for frame in frames if not frame.empty]
    if not frames:
        return RL_TRIALS.empty()
    table = pd.concat(frames, ignore_index=True)
    return table[["participant", *[c for c in table.columns if c != "participant"]]]


def run_rl_table(robot_logs: Mapping[str, str | PathLike], out_tsv: str | PathLike) -> None:
    """The ``rl_table`` stage: ``group/rl.tsv`` (:func:`rl_trials_table`)."""
    write_table(out_tsv, rl_trials_table(robot_logs), RL_TRIALS)
