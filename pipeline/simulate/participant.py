"""One simulated participant's session, in two halves: before and after the classifier is needed.

A session (docs/design.md, "The study's values") is an eyes-open and an eyes-closed baseline, the open-loop
condition (σ̄0 and σ̄1 drawn per trial) and the closed-loop condition (σ̄0 = 0.25, the CC-DDPG agent sets σ̄1 from the
DeepConvNet's reading of each trial's EEG). Only the closed loop needs the trained classifier, so the
session is simulated in two halves: :func:`simulate_first_half` (the baselines and the open loop) and
:func:`simulate_closed_loop`, which continues from the :class:`FirstHalf` the first left: the shared
clock and the state of the EEG generator's random stream. Run one after the other, in one process or in
two (the workflow runs the first halves while the classifier trains, ``docs/speed.md``), they write the
same bytes. Every recording shares one LSL-like clock; the EEG starts a little before and ends a little
after the robot log of its condition, as a lab's recordings do.

Nothing here imports torch before the closed loop runs: a first half's process does without it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mne
import numpy as np
import pandas as pd

from pipeline.channels import CH_NAMES_32
from pipeline.control.policy import OpenLoopPolicy
from pipeline.io.atomic import write_json
from pipeline.io.robot import write_robot_log
from pipeline.markers import TRIAL_END, TRIAL_START
from pipeline.naming import DEFAULT_TASKS
from pipeline.simulate.eeg import EEGTraits, simulate_recording, write_recording
from pipeline.simulate.eeg.bids import single_precision_on_disk
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.presets import Preset, recording_paths
from pipeline.simulate.questionnaire import TRIAL_COLUMNS
from pipeline.simulate.condition import ConditionResult, simulate_condition

if TYPE_CHECKING:
    from pipeline.control.conflict_net import ConflictClassifier

SESSION_CLOCK_START_S = 5000.0
"""LSL clock (s) at the start of the first baseline; LSL clocks count from the host's boot."""
GAP_S = 30.0
"""Time between two recordings of a session (instructions, cap check), s."""
EEG_MARGIN_S = 3.0
"""The EEG of a condition starts this long before its robot log and stops this long after it, s."""


@dataclass(frozen=True)
class ParticipantPlan:
    """What the study drew for one participant before their session (:func:`pipeline.simulate.study.plan_study`).

    Attributes
    ----------
    participant : str
        The BIDS label, ``01`` ….
    preset : Preset
        The study's size.
    seed_sequence : numpy.random.SeedSequence
        The participant's own seed; their eight random streams are spawned from it.
    corrupted : bool
        Whether their task recordings are corrupted.
    faults : dict
        The cap faults the preset fixes (``flat``, ``noisy``: whether they have one).
    """

    participant: str
    preset: Preset
    seed_sequence: np.random.SeedSequence
    corrupted: bool
    faults: dict[str, bool]

    def streams(self) -> dict[str, np.random.Generator]:
        """The participant's random streams, by use: the same streams at every call, in either half (the
        first eight children of their seed, derived without ``SeedSequence.spawn``, which counts its calls)."""
        names = ("operator", "eeg_traits", "rest", "open", "closed", "agent", "epoch", "eeg")
        seed = self.seed_sequence
        return {name: np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, index),
                                                                   pool_size=seed.pool_size))
                for index, name in enumerate(names)}


@dataclass(frozen=True)
class FirstHalf:
    """Where the first half of a session left off, for :func:`simulate_closed_loop`.

    Attributes
    ----------
    closedloop_t0 : float
        The shared clock at the closed loop's start, s.
    eeg_rng_state : dict
        The EEG generator's stream after the open loop's EEG (``bit_generator.state``).
    openloop_trials : DataFrame
        The open loop's trials, :data:`~pipeline.simulate.questionnaire.TRIAL_COLUMNS` (what the
        questionnaire reads).
    """

    closedloop_t0: float
    eeg_rng_state: dict[str, Any]
    openloop_trials: pd.DataFrame

    def to_json(self) -> dict[str, Any]:
        """A JSON mapping that :meth:`from_json` reads back exactly (floats by their shortest repr)."""
        return {"closedloop_t0": self.closedloop_t0, "eeg_rng_state": self.eeg_rng_state,
                "openloop_trials": trial_summary_json(self.openloop_trials)}

    @classmethod
    def from_json(cls, mapping: dict[str, Any]) -> FirstHalf:
        """The first half :meth:`to_json` wrote."""
        return cls(mapping["closedloop_t0"], mapping["eeg_rng_state"], pd.DataFrame(mapping["openloop_trials"]))


def trial_summary_json(trials: pd.DataFrame) -> dict[str, list]:
    """A condition's :data:`~pipeline.simulate.questionnaire.TRIAL_COLUMNS`, column by column, for JSON."""
    return {column: trials[column].tolist() for column in TRIAL_COLUMNS}


def _condition_events(result: ConditionResult) -> pd.DataFrame:
    """The EEG generator's events: the σ-threshold events plus the trials' start and end markers."""
    trials = result.trials
    bounds = pd.concat([
        pd.DataFrame({"t": trials["t_start"], "label": TRIAL_START, "trial": trials["trial"]}),
        pd.DataFrame({"t": trials["t_end"], "label": TRIAL_END, "trial": trials["trial"]}),
    ])
    bounds["conflict"] = None
    bounds["prediction_error"] = np.nan
    return pd.concat([result.events, bounds], ignore_index=True).sort_values("t", kind="stable")


def _write_eeg(simulated: tuple[mne.io.RawArray, dict, dict[str, np.ndarray]], root: Path, participant: str,
               role: str) -> None:
    """Write a recording from :func:`simulate_recording` into the dataset, by way of a copy on disk
    (:func:`single_precision_on_disk`): the recording in memory is freed before mne-bids converts it."""
    raw, truth, sources = simulated
    del simulated
    with single_precision_on_disk(raw, root) as staged:
        del raw
        write_recording(staged, truth, sources, root, participant, DEFAULT_TASKS[role], role)


def _write_condition(result: ConditionResult, role: str, participant: str, root: Path, eeg_traits: EEGTraits,
                     rng: np.random.Generator, corrupted: bool) -> None:
    """Write a condition's robot log and its EEG (margins on both sides) into the dataset."""
    paths = recording_paths(participant)[role]
    write_robot_log(root / paths["robot"], result.log)
    t_first, t_last = float(result.log.state["t"].iloc[0]), float(result.log.state["t"].iloc[-1])
    _write_eeg(simulate_recording("task", duration_s=t_last - t_first + 2 * EEG_MARGIN_S,
                                  events=_condition_events(result), traits=eeg_traits, rng=rng, corrupted=corrupted,
                                  t0_robot=t_first - EEG_MARGIN_S),
               root, participant, role)


def _eeg_traits(rng: np.random.Generator, faults: dict[str, bool]) -> EEGTraits:
    """A participant's EEG traits, with the cap faults the preset fixes (a channel of its own for each)."""
    traits = EEGTraits.draw(rng)
    channels = [name for name in CH_NAMES_32 if name not in (traits.flat_channel, traits.noisy_channel)]
    flat, noisy = traits.flat_channel, traits.noisy_channel
    if "flat" in faults:
        flat = (flat or str(rng.choice(channels))) if faults["flat"] else None
    if "noisy" in faults:
        noisy = (noisy or str(rng.choice([c for c in channels if c != flat]))) if faults["noisy"] else None
    return replace(traits, flat_channel=flat, noisy_channel=noisy)


def _traits(plan: ParticipantPlan, streams: dict[str, np.random.Generator]) -> tuple[OperatorTraits, EEGTraits]:
    """The participant's operator and EEG traits (drawn anew in each half, from their own streams)."""
    return OperatorTraits.draw(streams["operator"]), _eeg_traits(streams["eeg_traits"], plan.faults)


def simulate_first_half(plan: ParticipantPlan, root: Path) -> FirstHalf:
    """Simulate and write the baselines and the open loop of a session into ``root``.

    Returns
    -------
    FirstHalf
        What :func:`simulate_closed_loop` continues from.
    """
    streams = plan.streams()
    traits, eeg_traits = _traits(plan, streams)
    clock = SESSION_CLOCK_START_S
    for role in ("eyesopen", "eyesclosed"):
        _write_eeg(simulate_recording(role, duration_s=plan.preset.baseline_s, traits=eeg_traits, rng=streams["rest"],
                                      t0_robot=clock),
                   root, plan.participant, role)
        clock += plan.preset.baseline_s + GAP_S
    opened = simulate_condition(OpenLoopPolicy(streams["open"]), traits, duration_s=plan.preset.openloop_s,
                                rng=streams["open"], t0=clock,
                                metadata={"participant": plan.participant, "preset": plan.preset.name,
                                          "condition": "openloop"})
    _write_condition(opened, "openloop", plan.participant, root, eeg_traits, streams["eeg"], plan.corrupted)
    return FirstHalf(float(opened.log.state["t"].iloc[-1]) + GAP_S, streams["eeg"].bit_generator.state,
                     opened.trials[list(TRIAL_COLUMNS)])


def simulate_closed_loop(plan: ParticipantPlan, root: Path, classifier: ConflictClassifier,
                         first_half: FirstHalf) -> pd.DataFrame:
    """Simulate and write the closed loop of a session into ``root``, and the participant's traits.

    Returns
    -------
    DataFrame
        The closed loop's trials.
    """
    from pipeline.control.agent import CCDDPGPolicy  # torch, which only the closed loop needs
    from pipeline.control.closed_loop import make_closed_loop_hook  # torch, as above
    from pipeline.simulate.classifier_eeg import trial_epochs  # torch, as above

    streams = plan.streams()
    traits, eeg_traits = _traits(plan, streams)
    eeg_rng = np.random.Generator(np.random.PCG64())
    eeg_rng.bit_generator.state = first_half.eeg_rng_state
    hook = make_closed_loop_hook(classifier, trial_epochs(eeg_traits, streams["epoch"]))
    closed = simulate_condition(CCDDPGPolicy(streams["agent"]), traits, n_trials=plan.preset.closedloop_trials,
                                rng=streams["closed"], t0=first_half.closedloop_t0, trial_hook=hook,
                                metadata={"participant": plan.participant, "preset": plan.preset.name,
                                          "condition": "closedloop"})
    _write_condition(closed, "closedloop", plan.participant, root, eeg_traits, eeg_rng, plan.corrupted)
    truth = {"participant": plan.participant, "corrupted": plan.corrupted, "operator_traits": asdict(traits),
             "eeg_traits": asdict(eeg_traits)}
    write_json(root / "derivatives" / "simulation" / f"sub-{plan.participant}" / f"sub-{plan.participant}_traits.json",
               truth)
    return closed.trials
