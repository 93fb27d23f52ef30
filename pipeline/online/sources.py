"""The session's LSL sources: the simulated robot (125 Hz), the simulated EEG (1000 Hz), a recording's replay.

Each is a process target (:mod:`.processes`). Samples carry their own LSL
timestamps (the sample's time on the machine's clock) and are pushed when
that time has come, so the streams run in real time however far ahead a
trial is computed.

The robot runs the simulator's operator and admittance controller
(:class:`~pipeline.simulate.condition.ConditionStepper`) one trial at a time.
A receiver thread reads the agent's damping from :data:`.lsl.SIGMA_STREAM`
the moment it arrives (acknowledging it, with the time, on
:data:`.lsl.ACK_STREAM`); each trial starts with the latest setting, as the
study's agent sets one σ̄1 per trial. When a trial is computed the robot
tells the simulated brain (:data:`.lsl.BRAIN_STREAM`) when its first
σ-threshold event will happen and how large the operator's prediction error
is, so the EEG carries the response from that moment on.
"""

from __future__ import annotations

import json
import logging
import threading
import time

import numpy as np

from pipeline.control.policy import DampingSetting
from pipeline.io.eeg import read_raw
from pipeline.io.robot_log import STATE_COLUMNS
from pipeline.markers import TRIAL_END, TRIAL_START
from pipeline.online import lsl
from pipeline.online.live_eeg import LiveEEG
from pipeline.online.processes import Control
from pipeline.simulate.admittance import AdmittanceParams
from pipeline.simulate.eeg.head import SFREQ, head_model
from pipeline.simulate.eeg.traits import EEGTraits
from pipeline.simulate.operator import OperatorParams, OperatorTraits
from pipeline.simulate.condition import ConditionStepper

logger = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 60.0
"""How long a process waits for the streams it reads to appear (s)."""


def _sleep_until(t: float, clock) -> None:
    """Sleep until the LSL clock reads ``t``."""
    delay = t - clock()
    if delay > 0:
        time.sleep(delay)


class _SettingReceiver:
    """The robot's reader of the agent's damping: a thread that timestamps each setting on arrival."""

    def __init__(self, inlet, acks, control: Control) -> None:
        self.inlet, self.acks, self.control = inlet, acks, control
        self.lock = threading.Lock()
        self.latest: tuple[int, DampingSetting] | None = None
        self.received = threading.Condition(self.lock)
        self.thread = threading.Thread(target=self._run, name="sigma-receiver", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        from mne_lsl.lsl import local_clock  # here: loads liblsl, as in lsl.py

        while not self.control.should_stop():
            sample, _ = self.inlet.pull_sample(timeout=0.05)
            if sample is None or len(sample) == 0:
                continue
            t_received = local_clock()
            trial = int(sample[0])
            setting = DampingSetting(*(float(v) for v in sample[1:5]))
            with self.lock:
                self.latest = (trial, setting)
                self.received.notify_all()
            self.acks.push_sample([json.dumps({"trial": trial, "t_received": t_received,
                                               "sigma_1": setting.approach_sigma_1})])

    def wait_for(self, trial: int, timeout: float) -> tuple[int, DampingSetting] | None:
        """Wait until the setting for ``trial`` (or a later one) has arrived; the latest setting, or None."""
        deadline = time.monotonic() + timeout
        with self.lock:
            while (self.latest is None or self.latest[0] < trial) and not self.control.should_stop():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self.received.wait(min(remaining, 0.1))
            return self.latest


def robot_source(control: Control, *, n_trials: int, traits: OperatorTraits, seed: int,
                 operator: OperatorParams = OperatorParams(),
                 admittance: AdmittanceParams = AdmittanceParams(), setting_timeout_s: float = 30.0) -> None:
    """The simulated robot and its operator, live: state at 125 Hz, markers, the brain's events.

    Parameters
    ----------
    control : Control
        The session's signals.
    n_trials : int
        Trials to run; then the robot waits for the agent's answer to the last
        one (up to ``setting_timeout_s``) and ends.
    traits : OperatorTraits
        The participant.
    seed : int
        The operator's random stream.
    operator, admittance : dataclass
        The operator model and the controller (a short ``operator`` makes short trials).
    setting_timeout_s : float
        How long the first trial waits for the agent's first setting (s).
    """
    from mne_lsl.lsl import local_clock  # here: loads liblsl, as in lsl.py

    state_out = lsl.outlet(lsl.ROBOT_STREAM, "RobotState", len(STATE_COLUMNS), admittance.rate_hz, "float64",
                           channel_names=STATE_COLUMNS)
    markers = lsl.outlet(lsl.MARKER_STREAM, "Markers", 1, 0.0, "string")
    brain = lsl.outlet(lsl.BRAIN_STREAM, "SimulationTruth", 1, 0.0, "string")
    acks = lsl.outlet(lsl.ACK_STREAM, "Acks", 1, 0.0, "string")
    sigma_in = lsl.open_inlet(lsl.SIGMA_STREAM, timeout=CONNECT_TIMEOUT_S, should_stop=control.should_stop)
    if sigma_in is None:
        return
    receiver = _SettingReceiver(sigma_in, acks, control)
    control.ready()
    if not control.wait_go():
        return
    stepper = ConditionStepper(traits, rng=np.random.default_rng(seed), t0=local_clock(), admittance=admittance,
                               operator=operator)
    home = stepper.point
    first = np.zeros(len(STATE_COLUMNS))
    first[STATE_COLUMNS.index("t")] = local_clock()
    for name, value in zip(("q1", "q2", "q3", "q4", "q5", "q6"), (*stepper.q[:3], *admittance.wrist_joints)):
        first[STATE_COLUMNS.index(name)] = value
    for name, value in zip(("x", "y", "z", "sigma"), (*home[:3], home[3])):
        first[STATE_COLUMNS.index(name)] = value
    first[STATE_COLUMNS.index("sigma_0")], first[STATE_COLUMNS.index("sigma_1")] = np.nan, np.nan
    state_out.push_sample(first, timestamp=float(first[0]))  # the arm at rest: the agent's first state
    if receiver.wait_for(0, setting_timeout_s) is None:
        logger.warning("no damping setting from the agent within %.0f s", setting_timeout_s)
        return
    last_t = float(first[0])
    for trial in range(n_trials):
        if control.should_stop():
            return
        _, setting = receiver.latest
        plan = stepper.plan()
        t_start = max(local_clock() + 0.005, last_t + admittance.dt)  # computed before it starts
        stepped = stepper.run(plan, setting, t_start=t_start)
        state = stepper.state_table(stepped).to_numpy(dtype=float)
        if stepped.crossings:
            index = stepped.crossings[0][0]
            brain.push_sample([json.dumps({"t": float(stepped.times[index]), "trial": trial,
                                           "conflict": stepped.outcome.conflict,
                                           "prediction_error": stepped.event_rows[0][4]})])
        marks: dict[int, list[str]] = {0: [TRIAL_START]}
        for index, label in stepped.crossings:
            marks.setdefault(index, []).append(label)
        marks.setdefault(len(state) - 1, []).append(TRIAL_END)
        for k, row in enumerate(state):
            if control.should_stop():
                return
            _sleep_until(row[0], local_clock)
            state_out.push_sample(row, timestamp=float(row[0]))
            for label in marks.get(k, ()):
                markers.push_sample([label], timestamp=float(row[0]))
        last_t = float(state[-1, 0])
        logger.info("trial %d: σ̄1 %.3f, %d threshold markers", trial, setting.approach_sigma_1,
                    len(stepped.crossings))
    receiver.wait_for(n_trials, setting_timeout_s)
    _linger(control)


def eeg_source(control: Control, *, traits: EEGTraits, seed: int, chunk_samples: int = 10) -> None:
    """The simulated EEG, live: 32 channels at 1000 Hz in chunks, with the brain's responses to the robot's events.

    Parameters
    ----------
    control : Control
        The session's signals.
    traits : EEGTraits
        The participant.
    seed : int
        The EEG's random stream.
    chunk_samples : int
        Samples pushed at once (10 = every 10 ms, as an amplifier's blocks).
    """
    from mne_lsl.lsl import local_clock  # here: loads liblsl, as in lsl.py

    head = head_model()
    out = lsl.outlet(lsl.EEG_STREAM, "EEG", len(head.ch_names), SFREQ, "float32", channel_names=head.ch_names)
    brain = lsl.open_inlet(lsl.BRAIN_STREAM, timeout=CONNECT_TIMEOUT_S, should_stop=control.should_stop)
    if brain is None:
        return
    live = LiveEEG(traits, np.random.default_rng(seed))
    control.ready()
    if not control.wait_go():
        return
    t0 = local_clock()
    while not control.should_stop():
        events, _ = brain.pull_chunk(timeout=0.0)
        for (message,) in events:
            event = json.loads(message)
            live.add_event(int(round((event["t"] - t0) * SFREQ)), event["conflict"], event["prediction_error"])
        due = int((local_clock() - t0) * SFREQ) + 1 - live.n_read
        if due < chunk_samples:
            _sleep_until(t0 + (live.n_read + chunk_samples - 1) / SFREQ, local_clock)
            continue
        stamps = t0 + (live.n_read + np.arange(due)) / SFREQ
        out.push_chunk(np.ascontiguousarray(live.read(due).T), timestamp=stamps)


def replay_source(control: Control, *, path: str, chunk_samples: int = 10, speed: float = 1.0) -> None:
    """Replay a recording at its own rate: its samples on the EEG stream, its annotations on the marker stream.

    Any recording :func:`pipeline.io.eeg.read_raw` opens. Sample ``i`` gets the
    timestamp ``t0 + i / (speed · sfreq)`` and a marker the timestamp of its onset
    (divided by ``speed``); both are pushed when their time has come. The process
    ends after the last sample.

    Parameters
    ----------
    control : Control
        The session's signals.
    path : str
        The recording.
    chunk_samples : int
        Samples pushed at once.
    speed : float
        How many times faster than recorded.
    """
    from mne_lsl.lsl import local_clock  # here: loads liblsl, as in lsl.py

    raw = read_raw(path)
    sfreq = float(raw.info["sfreq"])
    data = np.ascontiguousarray(raw.get_data().T, dtype=np.float32)
    onsets = np.asarray(raw.annotations.onset, dtype=float) - raw.first_time
    labels = [str(label) for label in raw.annotations.description]
    order = np.argsort(onsets, kind="stable")
    out = lsl.outlet(lsl.EEG_STREAM, "EEG", data.shape[1], sfreq, "float32", channel_names=raw.ch_names)
    markers = lsl.outlet(lsl.MARKER_STREAM, "Markers", 1, 0.0, "string")
    control.ready()
    if not control.wait_go():
        return
    t0 = local_clock() + 0.01
    rate = speed * sfreq  # samples per second of the stream's clock
    sent, next_marker = 0, 0
    while sent < len(data) and not control.should_stop():
        stop = min(sent + chunk_samples, len(data))
        _sleep_until(t0 + (stop - 1) / rate, local_clock)
        out.push_chunk(data[sent:stop], timestamp=t0 + np.arange(sent, stop) / rate)
        sent = stop
        while next_marker < len(order) and onsets[order[next_marker]] * sfreq < sent - 0.5:
            i = order[next_marker]
            markers.push_sample([labels[i]], timestamp=t0 + onsets[i] / speed)
            next_marker += 1
    logger.info("replayed %d samples and %d markers of %s", sent, next_marker, path)
    _linger(control)


LINGER_S = 1.0
"""How long a source keeps its outlets after its last sample, so that every inlet has it (s)."""


def _linger(control: Control) -> None:
    """Keep the outlets open a moment (or until the session stops) before they close."""
    deadline = time.monotonic() + LINGER_S
    while time.monotonic() < deadline and not control.should_stop():
        time.sleep(0.05)
