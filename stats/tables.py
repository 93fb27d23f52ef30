"""The group's tidy tables, gathered from every participant's stage outputs.

What the Snakefile's group rules write (DESIGN §3): ``group/bandpower.tsv``,
``group/behaviour.tsv`` (+ the per-sample table), ``group/rl.tsv`` (the
closed loop's ``/rl/trial`` rows of every participant) and
``group/exclusions.tsv`` (who was left out of what, and why).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from os import PathLike

import pandas as pd

from pipeline.io.atomic import write_tsv
from pipeline.io.robot import RL_TOPIC, read_robot_log
from pipeline.naming import names_from_path
from pipeline.parameters import Parameters
from stats.group import collect_bandpower, collect_behaviour, collect_behaviour_samples

EXCLUSION_COLUMNS = ("participant", "condition", "scope", "reason")
"""``scope`` is ``all`` (excluded in the manifest) or ``eeg`` (a recording that failed screening)."""


def write_group_tables(psd_tsvs: Iterable[str | PathLike], behaviour_tsvs: Iterable[str | PathLike],
                       sample_tsvs: Iterable[str | PathLike], *, bandpower_out: str | PathLike,
                       behaviour_out: str | PathLike, samples_out: str | PathLike, params: Parameters) -> None:
    """Gather the per-recording spectra and behaviour into the group tables.

    Parameters
    ----------
    psd_tsvs, behaviour_tsvs, sample_tsvs : iterable of path-like
        Outputs of the ``psd`` and ``behaviour`` stages.
    bandpower_out, behaviour_out, samples_out : path-like
        ``group/bandpower.tsv``, ``group/behaviour.tsv`` and the per-sample table.
    params : Parameters
        ``params.bands`` sets the bands.
    """
    write_tsv(bandpower_out, collect_bandpower(psd_tsvs, params.bands))
    write_tsv(behaviour_out, collect_behaviour(behaviour_tsvs))
    write_tsv(samples_out, collect_behaviour_samples(sample_tsvs))


def exclusions_table(manifest_exclusions: Mapping[str, str], screen_records: Iterable[str | PathLike]) -> pd.DataFrame:
    """Who is left out: participants the manifest excludes, and recordings that failed screening.

    Parameters
    ----------
    manifest_exclusions : mapping
        ``{participant: reason}`` from the manifest.
    screen_records : iterable of path-like
        The screening stage's ``sub-<id>_acq-<role>_screen.json`` files.

    Returns
    -------
    DataFrame
        :data:`EXCLUSION_COLUMNS`, one row per exclusion.
    """
    rows = [{"participant": p, "condition": "all", "scope": "all", "reason": reason}
            for p, reason in sorted(manifest_exclusions.items())]
    for path in screen_records:
        with open(path) as handle:
            record = json.load(handle)
        if not record["usable"]:
            participant, condition = names_from_path(path)
            rows.append({"participant": participant, "condition": condition, "scope": "eeg",
                         "reason": record["reason"]})
    return pd.DataFrame(rows, columns=list(EXCLUSION_COLUMNS))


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
        return pd.DataFrame(columns=["participant", "trial", "action", "actor_loss", "critic_loss"])
    table = pd.concat(frames, ignore_index=True)
    return table[["participant", *[c for c in table.columns if c != "participant"]]]
