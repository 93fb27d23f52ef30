"""One experimental condition: trials of the operator pushing the robot, logged at 125 Hz.

:func:`simulate_condition` couples the :class:`~.operator.Operator` and the
:class:`~.admittance.AdmittanceController` sample by sample, asks a
:class:`~.policy.Policy` for each trial's damping and returns everything a
lab would have recorded (the robot log of docs/design.md, "Files") together with what only
a simulation knows (each event's conflict level and prediction error).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline import __version__
from pipeline.control.policy import DampingSetting, Policy, TrialObservation, TrialOutcome, trial_summary
from pipeline.io.robot_log import STATE_COLUMNS, RobotLog, empty_rl_trials
from pipeline.markers import CONFLICT_LEVELS, TRIAL_END, TRIAL_START
from pipeline.simulate.admittance import AdmittanceController, AdmittanceParams
from pipeline.simulate.threshold_markers import threshold_crossings
from pipeline.simulate.operator import Operator, OperatorParams, OperatorTraits, ReachPlan

logger = logging.getLogger(__name__)

TrialHook = Callable[[TrialOutcome], float | Mapping[str, float]]

EVENT_WINDOW_S = 0.4
"""An event's prediction error is the peak within this long after its marker (the study's epoch, 0–400 ms)."""

_TRIAL_COLUMNS = ("q1", "q2", "q3", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                  "sigma", "damping_scale", "approaching", "prediction_error")
_COL = {name: i for i, name in enumerate(_TRIAL_COLUMNS)}


@dataclass(frozen=True)
class ConditionResult:
    """A simulated condition.

    Attributes
    ----------
    log : RobotLog
        The robot log (state at 125 Hz, markers, RL trials in the closed loop).
    events : pandas.DataFrame
        One row per σ-threshold marker: ``t, label, trial, conflict,
        prediction_error`` (the peak prediction error within
        :data:`EVENT_WINDOW_S` after the marker; ``conflict`` is the level of the
        trial's approach).
    trials : pandas.DataFrame
        One row per trial: ``trial, t_start, t_end, sigma_0, sigma_1`` (the
        approaching pair), ``away_sigma_0, away_sigma_1, conflict,
        prediction_error, abruptness, peak_jerk, peak_acceleration,
        mean_position, mean_velocity, mean_force, peak_force, min_sigma,
        belief_sigma_0, belief_sigma_1, stiffness, reward`` and any losses the
        policy or values the trial hook returned.
    signals : pandas.DataFrame
        Per sample, beside the log: ``t, trial, damping_scale, prediction_error``.
    traits : OperatorTraits
        The participant.
    """

    log: RobotLog
    events: pd.DataFrame
    trials: pd.DataFrame
    signals: pd.DataFrame
    traits: OperatorTraits


def simulate_condition(policy: Policy, traits: OperatorTraits, *, n_trials: int | None = None,
                       duration_s: float | None = None, rng: np.random.Generator, t0: float = 0.0,
                       trial_hook: TrialHook | None = None,
                       admittance: AdmittanceParams = AdmittanceParams(),
                       operator: OperatorParams = OperatorParams(),
                       metadata: Mapping[str, Any] | None = None) -> ConditionResult:
    """Simulate one condition: a sequence of trials under ``policy``.

    Parameters
    ----------
    policy : Policy
        Sets each trial's damping (``select``) and learns from it (``update``).
    traits : OperatorTraits
        The participant.
    n_trials : int | None
        Run this many trials. Give exactly one of ``n_trials`` and ``duration_s``.
    duration_s : float | None
        Run whole trials while they fit into this many seconds (~100 in 15 min).
    rng : numpy.random.Generator
        Source of the operator's variability (reaches, noise, misjudgements).
    t0 : float
        Time of the first sample on the shared clock (s).
    trial_hook : callable | None
        ``trial_hook(outcome)`` after every trial returns the reward for
        ``policy.update``: a float, or a mapping with ``"reward"`` and
        optionally ``"r_prime"``, ``"r_cnn"``, ``"conflict_class"`` (recorded
        in ``/rl/trial``). Without a hook the reward is None and the log has no
        RL trials (open loop).
    admittance, operator : dataclass
        Constants of the controller and of the operator model.
    metadata : mapping | None
        Stored in the robot log's metadata (participant, condition, seed, …).

    Returns
    -------
    ConditionResult
    """
    if (n_trials is None) == (duration_s is None):
        raise ValueError("give exactly one of n_trials and duration_s")
    stepper = ConditionStepper(traits, rng=rng, t0=t0, admittance=admittance, operator=operator)
    dt = admittance.dt
    blocks, settings, marker_rows, event_rows, trial_rows, rl_rows = [], [], [], [], [], []
    while n_trials is None or len(trial_rows) < n_trials:
        plan = stepper.plan()
        if duration_s is not None and (stepper.n_done + plan.n_samples) * dt > duration_s + 1e-9:
            break
        chosen_from = stepper.observation
        setting = policy.select(chosen_from)
        stepped = stepper.run(plan, setting)
        outcome = stepped.outcome
        blocks.append(stepped.rows)
        settings.append(np.repeat([[setting.approach_sigma_0, setting.approach_sigma_1, setting.away_sigma_0,
                                    setting.away_sigma_1]], plan.n_samples, axis=0))
        event_rows += stepped.event_rows
        marker_rows += stepped.marker_rows
        hooked = _reward(trial_hook(outcome)) if trial_hook is not None else {}
        losses = policy.update(outcome, hooked.get("reward"))
        trial_rows.append({"trial": outcome.trial, "t_start": outcome.t_start, "t_end": outcome.t_end,
                           "sigma_0": setting.approach_sigma_0, "sigma_1": setting.approach_sigma_1,
                           "away_sigma_0": setting.away_sigma_0, "away_sigma_1": setting.away_sigma_1,
                           "conflict": outcome.conflict, "prediction_error": outcome.prediction_error,
                           "abruptness": outcome.abruptness, **stepped.summary,
                           "belief_sigma_0": stepped.belief[0], "belief_sigma_1": stepped.belief[1],
                           "stiffness": plan.stiffness_n_per_m, "reward": hooked.get("reward", np.nan),
                           **{k: v for k, v in hooked.items() if k != "reward"}, **losses})
        if trial_hook is not None:
            rl_rows.append(_rl_row(chosen_from, outcome, losses, hooked))
    n_done = stepper.n_done
    logger.info("simulated %d trials (%.0f s), %d threshold events", len(trial_rows), n_done * dt, len(event_rows))
    state, signals = _state_table(blocks, settings, t0=t0, params=admittance)
    log = RobotLog(state=state, markers=pd.DataFrame(marker_rows, columns=["t", "label"]),
                   rl_trials=pd.DataFrame(rl_rows) if rl_rows else empty_rl_trials(),
                   metadata={**(metadata or {}), "operator_traits": asdict(traits), "rate_hz": admittance.rate_hz,
                             "software": f"neuroadapt {__version__}"})
    events = pd.DataFrame(event_rows, columns=["t", "label", "trial", "conflict", "prediction_error"])
    return ConditionResult(log=log, events=events, trials=pd.DataFrame(trial_rows), signals=signals, traits=traits)


@dataclass(frozen=True)
class SteppedTrial:
    """One trial run by :class:`ConditionStepper`.

    Attributes
    ----------
    rows : ndarray
        Per sample (the trial's own table, one column per name in ``_TRIAL_COLUMNS``).
    times : ndarray
        Each sample's time on the shared clock (s).
    crossings : list of (int, str)
        Sample index and label of each σ-threshold marker.
    event_rows : list of tuple
        ``(t, label, trial, conflict, prediction_error)`` per σ-threshold marker
        (the rows of :attr:`ConditionResult.events`).
    marker_rows : list of tuple
        ``(t, label)``: trial start, the σ-threshold markers, trial end.
    summary : dict
        :func:`~pipeline.control.policy.trial_summary` of the whole trial.
    belief : tuple of float
        The operator's belief (σ̄0, σ̄1) when the trial started.
    outcome : TrialOutcome
        What the policy learns from.
    """

    rows: np.ndarray
    times: np.ndarray
    crossings: list[tuple[int, str]]
    event_rows: list[tuple]
    marker_rows: list[tuple[float, str]]
    summary: dict[str, float]
    belief: tuple[float, float]
    outcome: TrialOutcome


class ConditionStepper:
    """The operator pushing the robot, one trial at a time (the loop of :func:`simulate_condition`).

    :meth:`plan` draws the next reach, :meth:`run` runs it under a damping
    setting; between the two a caller chooses the setting (a policy, or a
    live agent whose σ̄1 arrives over the network).

    Parameters
    ----------
    traits : OperatorTraits
        The participant.
    rng : numpy.random.Generator
        The operator's variability.
    t0 : float
        Time of the first sample on the shared clock (s).
    admittance, operator : dataclass
        Constants of the controller and of the operator model.
    """

    def __init__(self, traits: OperatorTraits, *, rng: np.random.Generator, t0: float = 0.0,
                 admittance: AdmittanceParams = AdmittanceParams(),
                 operator: OperatorParams = OperatorParams()) -> None:
        self.rng, self.t0, self.admittance = rng, t0, admittance
        self.controller = AdmittanceController(admittance)
        self.person = Operator(traits, operator, rate_hz=admittance.rate_hz, arm=self.controller.arm)
        self.q = tuple(operator.home_pose)
        self.point = self.controller.arm.evaluate(*self.q)
        self.v = (0.0, 0.0, 0.0)
        self.observation = TrialObservation(trial=0, position=math.hypot(*self.point[:3]), velocity=0.0, force=0.0,
                                            sigma=self.point[3])
        self.n_done = 0
        self.n_trials = 0

    def plan(self) -> ReachPlan:
        """The next reach, from where the arm is."""
        return self.person.plan_reach(self.rng, np.array(self.point[:3]))

    def run(self, plan: ReachPlan, setting: DampingSetting, t_start: float | None = None) -> SteppedTrial:
        """Run ``plan`` under ``setting``; the operator scores and learns from it.

        Parameters
        ----------
        plan : ReachPlan
            From :meth:`plan`.
        setting : DampingSetting
            The trial's damping.
        t_start : float | None
            Time of the trial's first sample; default: right after the last
            trial (``t0`` plus the samples run so far).
        """
        dt = self.admittance.dt
        trial = self.n_trials
        belief = self.person.belief
        rows, self.q, self.point, self.v = _run_trial(self.controller, self.person, plan, setting, self.q,
                                                      self.point, self.v)
        if t_start is None:
            t_start = self.t0 + self.n_done * dt
        times = t_start + np.arange(plan.n_samples) * dt
        self.n_done += plan.n_samples
        self.n_trials += 1
        size, abruptness, conflict = self.person.score_approach(rows[:plan.n_approach, _COL["prediction_error"]])
        self.person.learn(setting, size)
        crossings = threshold_crossings(rows[:, _COL["sigma"]], rows[:, _COL["approaching"]] > 0.5,
                                        setting.approach_sigma_0, setting.approach_sigma_1)
        window = int(round(EVENT_WINDOW_S / dt))
        events = tuple((float(times[i]), label) for i, label in crossings)
        event_rows = [(float(times[i]), label, trial, conflict,
                       float(rows[i:i + window, _COL["prediction_error"]].max())) for i, label in crossings]
        marker_rows = [(float(times[0]), TRIAL_START), *events, (float(times[-1]), TRIAL_END)]
        summary = _trial_summary(rows, dt)
        self.observation = TrialObservation(trial=trial + 1, position=summary["mean_position"],
                                            velocity=summary["mean_velocity"], force=summary["mean_force"],
                                            sigma=summary["min_sigma"], previous=setting)
        outcome = TrialOutcome(trial=trial, setting=setting, t_start=float(times[0]), t_end=float(times[-1]),
                               conflict=conflict, prediction_error=size, abruptness=abruptness,
                               peak_jerk=summary["peak_jerk"], peak_force=summary["peak_force"],
                               events=events, observation=self.observation)
        return SteppedTrial(rows=rows, times=times, crossings=crossings, event_rows=event_rows,
                            marker_rows=marker_rows, summary=summary, belief=belief, outcome=outcome)

    def state_table(self, stepped: SteppedTrial) -> pd.DataFrame:
        """The ``/robot/state`` rows of one trial (acceleration from the trial's own samples)."""
        setting = stepped.outcome.setting
        pairs = np.repeat([[setting.approach_sigma_0, setting.approach_sigma_1, setting.away_sigma_0,
                            setting.away_sigma_1]], len(stepped.rows), axis=0)
        state, _ = _state_table([stepped.rows], [pairs], t0=float(stepped.times[0]), params=self.admittance)
        return state


def _run_trial(controller: AdmittanceController, person: Operator, plan: ReachPlan, setting: DampingSetting,
               q: tuple, point: tuple, v: tuple) -> tuple[np.ndarray, tuple, tuple, tuple]:
    """Run one trial sample by sample; rows follow :data:`_TRIAL_COLUMNS`."""
    n, delay = plan.n_samples, person.delay_samples
    anchor = controller.dt / person.params.model_anchor_s
    belief = person.belief
    misjudgement = plan.misjudgement
    peak_speed = plan.peak_speed
    update, step, force = controller.admittance_update, controller.step, person.hand_force
    stiffness = plan.stiffness_n_per_m
    intention = list(zip(plan.position.tolist(), plan.velocity.tolist(), plan.force_noise.tolist()))
    seen_x, seen_v = [point[:3]] * delay, [v] * delay
    predicted = v
    pe = 0.0
    rows = []
    for k in range(n):
        x_now = point[:3]
        seen_x.append(x_now)
        seen_v.append(v)
        f = force(stiffness, *intention[k], seen_x[k], seen_v[k])
        sigma = point[3]
        gradient = point[4:7]
        q_next, point_next, v_next, kappa, approaching = step(q, point, v, f, setting)
        rows.append((q[0], q[1], q[2], x_now[0], x_now[1], x_now[2], v[0], v[1], v[2], f[0], f[1], f[2],
                     sigma, kappa, approaching, pe))
        anchored = (predicted[0] + (v[0] - predicted[0]) * anchor, predicted[1] + (v[1] - predicted[1]) * anchor,
                    predicted[2] + (v[2] - predicted[2]) * anchor)
        predicted = update(anchored, f, sigma + misjudgement, gradient, belief, None)[:3]
        pe = math.sqrt((v_next[0] - predicted[0]) ** 2 + (v_next[1] - predicted[1]) ** 2
                       + (v_next[2] - predicted[2]) ** 2) / peak_speed
        q, point, v = q_next, point_next, v_next
    return np.array(rows, dtype=float), q, point, v


def _trial_summary(rows: np.ndarray, dt: float) -> dict[str, float]:
    """:func:`~pipeline.control.policy.trial_summary` of a trial's rows (``_TRIAL_COLUMNS``)."""
    return trial_summary(rows[:, [_COL["x"], _COL["y"], _COL["z"]]], rows[:, [_COL["vx"], _COL["vy"], _COL["vz"]]],
                         rows[:, [_COL["fx"], _COL["fy"], _COL["fz"]]], rows[:, _COL["sigma"]], dt)


def _reward(value: float | Mapping[str, float]) -> dict[str, float]:
    if isinstance(value, Mapping):
        if "reward" not in value:
            raise ValueError("a trial hook's mapping must hold 'reward'")
        return {k: float(v) for k, v in value.items()}
    return {"reward": float(value)}


def _rl_row(chosen_from: TrialObservation, outcome: TrialOutcome, losses: Mapping[str, float],
            hooked: Mapping[str, float]) -> dict[str, float]:
    """One ``/rl/trial`` message: the state the action was chosen from, the action and its reward."""
    state = {f"state_{i + 1}": float(value) for i, value in enumerate(chosen_from.as_array())}
    return {"t": outcome.t_end, "trial": outcome.trial, **state, "action": outcome.setting.approach_sigma_1,
            "r_prime": hooked.get("r_prime", np.nan), "r_cnn": hooked.get("r_cnn", np.nan),
            "reward": hooked["reward"], "actor_loss": losses.get("actor_loss", np.nan),
            "critic_loss": losses.get("critic_loss", np.nan),
            "conflict_class": int(hooked.get("conflict_class", CONFLICT_LEVELS.index(outcome.conflict)))}


def _state_table(blocks: list[np.ndarray], settings: list[np.ndarray], *, t0: float,
                 params: AdmittanceParams) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The ``/robot/state`` table (the one place a RobotLog's state is built) and the extra signals.

    ``x`` is the wrist centre, the point the admittance moves; the wrist joints
    q4–q6 stay locked at :attr:`AdmittanceParams.wrist_joints`. Acceleration is
    the backward difference of velocity; ``sigma_0`` and ``sigma_1`` are the
    pair in force at each sample (approaching or moving away).
    """
    rows, pairs = np.vstack(blocks), np.vstack(settings)
    dt = params.dt
    t = t0 + np.arange(len(rows)) * dt
    velocity = rows[:, [_COL["vx"], _COL["vy"], _COL["vz"]]]
    acceleration = np.vstack([np.zeros((1, 3)), np.diff(velocity, axis=0) / dt])
    approaching = rows[:, _COL["approaching"]] > 0.5
    columns: dict[str, np.ndarray] = {"t": t}
    columns.update({name: rows[:, _COL[name]] for name in ("q1", "q2", "q3")})
    columns.update({name: np.full(len(rows), value) for name, value in zip(("q4", "q5", "q6"), params.wrist_joints)})
    columns.update({name: rows[:, _COL[name]] for name in ("x", "y", "z", "vx", "vy", "vz")})
    columns.update({name: acceleration[:, i] for i, name in enumerate(("ax", "ay", "az"))})
    columns.update({name: rows[:, _COL[name]] for name in ("fx", "fy", "fz", "sigma")})
    columns["sigma_0"] = np.where(approaching, pairs[:, 0], pairs[:, 2])
    columns["sigma_1"] = np.where(approaching, pairs[:, 1], pairs[:, 3])
    columns["approaching"] = approaching
    state = pd.DataFrame({name: columns[name] for name in STATE_COLUMNS})
    trial = np.repeat(np.arange(len(blocks)), [len(b) for b in blocks])
    signals = pd.DataFrame({"t": t, "trial": trial, "damping_scale": rows[:, _COL["damping_scale"]],
                            "prediction_error": rows[:, _COL["prediction_error"]]})
    return state, signals
