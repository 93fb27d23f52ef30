"""Behaviour from the robot log: hand force and end-effector acceleration per third.

The force is the magnitude of the hand force ``|f_h|`` (N) and the acceleration
the magnitude of the end effector's ``|ẍ|`` (m/s²), one value per 125-Hz
sample. Samples are split into thirds the way the EEG epochs are
(:mod:`pipeline.preprocess.segments`, on the robot's clock), and averaged per
third for the participant-level tables.
"""

from __future__ import annotations

import logging
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.config.parameters import Parameters
from pipeline.errors import InputError
from pipeline.io.robot import read_robot_log
from pipeline.io.robot_source import RobotSource
from pipeline.markers import MarkerMapping
from pipeline.naming import names_from_path
from pipeline.preprocess.segments import assign_segments, segment_edges, segment_names
from pipeline.table_schemas import BEHAVIOUR, BEHAVIOUR_SAMPLES, write_table

logger = logging.getLogger(__name__)

#: The measures and the state columns they are the magnitude of.
MEASURES: dict[str, tuple[str, str, str]] = {"force": ("fx", "fy", "fz"), "acceleration": ("ax", "ay", "az")}
#: Columns of the per-third table (``group/behaviour.tsv``).
BEHAVIOUR_COLUMNS = BEHAVIOUR.names
#: Columns of the per-sample table.
SAMPLE_COLUMNS = BEHAVIOUR_SAMPLES.names


def behaviour_samples(state: pd.DataFrame, markers: pd.DataFrame, params: Parameters) -> pd.DataFrame:
    """Force and acceleration magnitude of every sample inside the session's span.

    Parameters
    ----------
    state : DataFrame
        :attr:`pipeline.io.robot_log.RobotLog.state` (columns ``t, fx, fy, fz, ax, ay, az`` …).
    markers : DataFrame
        :attr:`pipeline.io.robot_log.RobotLog.markers` (``t, label``).
    params : Parameters
        ``params.epochs`` gives the number of segments and the span.

    Returns
    -------
    samples : DataFrame
        Columns ``segment, t, force, acceleration``; samples outside the span are left out.
    """
    p = params.epochs
    t = state["t"].to_numpy(float)
    edges = segment_edges(markers, float(t.min()), float(t.max()), p.n_segments, p.segment_span)
    index = assign_segments(t, edges)
    inside = index >= 0
    samples = pd.DataFrame({"segment": np.array(segment_names(p.n_segments))[index[inside]], "t": t[inside]})
    for measure, columns in MEASURES.items():
        samples[measure] = np.linalg.norm(state.loc[inside, list(columns)].to_numpy(float), axis=1)
    return samples


def behaviour_by_segment(samples: pd.DataFrame) -> pd.DataFrame:
    """Mean of each measure per third (columns ``segment, measure, value, n_samples``)."""
    long = samples.melt(id_vars=["segment", "t"], value_vars=list(MEASURES), var_name="measure")
    table = long.groupby(["segment", "measure"], sort=True)["value"].agg(["mean", "size"]).reset_index()
    return table.rename(columns={"mean": "value", "size": "n_samples"})


def run_behaviour(robot_mcap: str | PathLike, behaviour_out: str | PathLike, samples_out: str | PathLike,
                  params: Parameters, *, participant: str | None = None, condition: str | None = None,
                  markers: MarkerMapping | None = None, robot_source: RobotSource | None = None) -> dict[str, Path]:
    """The behaviour stage: a robot log → per-third means and per-sample values (TSV).

    Parameters
    ----------
    robot_mcap : path-like
        The session's robot log (``sub-<id>_…acq-<condition>_robot.mcap``).
    behaviour_out, samples_out : path-like
        TSVs with :data:`BEHAVIOUR_COLUMNS` and :data:`SAMPLE_COLUMNS`.
    params : Parameters
        The manifest's parameters.
    participant, condition : str | None
        Default: read from ``robot_mcap``'s name.
    markers : MarkerMapping | None
        The lab's marker labels (``Recording.markers``): the trial bounds of the session span.
    robot_source : RobotSource | None
        How a lab's robot log is read (``Manifest.robot``).

    Returns
    -------
    outputs : dict
        ``{"behaviour": behaviour_out, "samples": samples_out}``.
    """
    if participant is None or condition is None:
        parsed = names_from_path(robot_mcap)
        participant, condition = participant or parsed[0], condition or parsed[1]
    log = read_robot_log(robot_mcap, source=robot_source, markers=markers, params=params.robot_log)
    if log.state.empty:
        raise InputError(robot_mcap, "the robot log holds no state samples")
    try:
        samples = behaviour_samples(log.state, log.markers, params)
    except ValueError as err:
        raise InputError(robot_mcap, str(err)) from None
    if samples.isna().any().any():
        raise InputError(robot_mcap, "NaN force or acceleration samples inside the session's span")
    keys = {"participant": participant, "condition": condition}
    table = behaviour_by_segment(samples).assign(**keys)
    write_table(behaviour_out, table, BEHAVIOUR)
    write_table(samples_out, samples.assign(**keys), BEHAVIOUR_SAMPLES)
    logger.info("%s: %d samples in %d segments", robot_mcap, len(samples), samples["segment"].nunique())
    return {"behaviour": Path(behaviour_out), "samples": Path(samples_out)}
