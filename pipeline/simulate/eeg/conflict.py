"""The conflict source: an anterior-cingulate dipole driven by the operator's prediction error.

Each σ-threshold event evokes, after a participant-specific latency, a
prediction-error negativity (a phase-locked negative deflection at
fronto-central sites, 50–250 ms) and a burst of frontal-midline theta and
delta with random phase (induced power). Both scale with that event's
prediction error. The conflict level shapes the timing: an abrupt mismatch
(``sudden``) is detected at a well-defined moment, a gradual one (``slow``, or
none at all) at a more variable one, so its latency jitters more.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.simulate.eeg.background import simulate_background
from pipeline.simulate.eeg.head import SFREQ, channel_weights, head_model
from pipeline.simulate.eeg.planted import PlantedSource
from pipeline.simulate.eeg.traits import EEGTraits

#: Conflict levels and their class codes (docs/contracts.md).
CONFLICT_LEVELS = ("none", "slow", "sudden")

#: Marker labels of the σ-threshold crossings; each evokes a response.
THRESHOLD_LABELS = ("sigma_q", "sigma_half", "sigma_quarter", "sigma_eighth")

#: Electrode the cingulate dipole points toward (before the participant's tilt).
ACC_AIM_CHANNEL = "FCz"


def _default_jitter() -> dict[str, float]:
    return {"none": 0.03, "slow": 0.03, "sudden": 0.01}


@dataclass(frozen=True)
class ConflictParams:
    """How the cingulate source responds to one σ-threshold event."""

    prediction_error_scale: float = 1.0
    """Prediction error that evokes the responses below (their sizes grow as
    ``prediction_error / prediction_error_scale``). 1.0 suits errors normalised
    to 0–1; for an operator model whose errors run on another scale, set it to
    the size of a clearly conflicting approach."""
    negativity_nam_per_pe: float = 80.0
    """Peak dipole moment of the negativity per unit (scaled) prediction error, nA·m (≈ 10 µV at FCz)."""
    negativity_width_s: float = 0.035
    """Standard deviation of the negativity's Gaussian time course, s (so it spans ≈ 50–250 ms)."""
    theta_nam_per_pe: float = 60.0
    """Amplitude of the theta burst per unit (scaled) prediction error, nA·m."""
    delta_nam_per_pe: float = 50.0
    """Amplitude of the delta burst per unit (scaled) prediction error, nA·m."""
    delta_freq_hz: float = 3.0
    """Frequency of the delta burst, Hz."""
    burst_latency_s: float = 0.22
    """Centre of the theta/delta burst's envelope after the event, s."""
    burst_width_s: float = 0.1
    """Standard deviation of the burst's Gaussian envelope, s."""
    latency_jitter_s: dict[str, float] = field(default_factory=_default_jitter)
    """Trial-to-trial latency jitter (SD, s) for each conflict level."""
    amplitude_cv: float = 0.3
    """Trial-to-trial variation of response size (log-normal σ)."""
    window_s: float = 0.7
    """Length of one response, s (the burst has decayed by then)."""


def acc_orientation(traits: EEGTraits) -> np.ndarray:
    """The participant's cingulate dipole orientation (unit vector, head coordinates).

    Nominally it points from the source toward :data:`ACC_AIM_CHANNEL`; the
    participant's ``acc_tilt_deg`` turns it away by that angle in the
    direction ``acc_tilt_azimuth_deg``.
    """
    head = head_model()
    aim = head.electrodes[head.ch_names.index(ACC_AIM_CHANNEL)] - head.acc_pos_head
    aim /= np.linalg.norm(aim)
    first = np.cross(aim, [1.0, 0.0, 0.0])
    first /= np.linalg.norm(first)
    second = np.cross(aim, first)
    tilt, azimuth = np.deg2rad(traits.acc_tilt_deg), np.deg2rad(traits.acc_tilt_azimuth_deg)
    return np.cos(tilt) * aim + np.sin(tilt) * (np.cos(azimuth) * first + np.sin(azimuth) * second)


def acc_pattern(traits: EEGTraits) -> np.ndarray:
    """Scalp pattern of the cingulate dipole in V/(A·m), shape (32,)."""
    return head_model().acc_gain @ acc_orientation(traits)


def conflict_response(conflict: str, prediction_error: float, traits: EEGTraits, rng: np.random.Generator,
                      params: ConflictParams = ConflictParams()) -> tuple[np.ndarray, float]:
    """Dipole moment (nA·m) of one event's response, from the event onward.

    Parameters
    ----------
    conflict : {'none', 'slow', 'sudden'}
        The approach's conflict level (sets the latency jitter).
    prediction_error : float
        The operator model's prediction error for this event (≥ 0; negative
        values count as 0).
    traits : EEGTraits
        The participant.
    rng : numpy.random.Generator
        The random source.
    params : ConflictParams
        Response model.

    Returns
    -------
    moment : ndarray, shape (round(window_s * SFREQ),)
        The moment from the event onward; negative values give a negativity at FCz.
    latency : float
        This response's negativity latency in s after the event.
    """
    if conflict not in CONFLICT_LEVELS:
        raise ValueError(f"conflict must be one of {CONFLICT_LEVELS}, not {conflict!r}")
    t = np.arange(round(params.window_s * SFREQ)) / SFREQ
    shift = params.latency_jitter_s[conflict] * rng.standard_normal()
    latency = max(traits.negativity_latency_s + shift, 0.0)
    relative_error = max(float(prediction_error), 0.0) / params.prediction_error_scale
    size = relative_error * traits.conflict_gain * rng.lognormal(0.0, params.amplitude_cv, 3)
    negativity = -size[0] * params.negativity_nam_per_pe * np.exp(-0.5 * ((t - latency) / params.negativity_width_s) ** 2)
    envelope = np.exp(-0.5 * ((t - params.burst_latency_s - shift) / params.burst_width_s) ** 2)
    phase = rng.uniform(0.0, 2 * np.pi, 2)
    burst = envelope * (size[1] * params.theta_nam_per_pe * np.cos(2 * np.pi * traits.theta_freq_hz * t + phase[0])
                        + size[2] * params.delta_nam_per_pe * np.cos(2 * np.pi * params.delta_freq_hz * t + phase[1]))
    return negativity + burst, latency


def conflict_source(onsets: np.ndarray, conflicts: list[str], prediction_errors: np.ndarray, n_times: int,
                    traits: EEGTraits, rng: np.random.Generator,
                    params: ConflictParams = ConflictParams()) -> tuple[PlantedSource, list[float]]:
    """The cingulate source's activity over a recording.

    Parameters
    ----------
    onsets : ndarray of int
        Sample of each σ-threshold event (when the brain sees it).
    conflicts : list of str
        Conflict level of each event.
    prediction_errors : ndarray
        Prediction error of each event.
    n_times : int
        Length of the recording in samples.
    traits, rng, params
        As in :func:`conflict_response`.

    Returns
    -------
    source : PlantedSource
        Kind and name ``conflict``; episodes are the responses.
    latencies : list of float
        Each event's negativity latency after the event, s.
    """
    moment = np.zeros(n_times)
    latencies = []
    for onset, conflict, error in zip(onsets, conflicts, prediction_errors):
        response, latency = conflict_response(conflict, error, traits, rng, params)
        stop = min(n_times, onset + response.size)
        if onset >= 0:
            moment[onset:stop] += response[: stop - onset]
        latencies.append(latency)
    pattern = acc_pattern(traits)
    peak = np.max(np.abs(pattern))
    return PlantedSource(kind="conflict", name="conflict", pattern=pattern,
                         time_course=moment * 1e-9 * peak * 1e6,
                         onsets_s=list(np.asarray(onsets) / SFREQ),
                         durations_s=[params.window_s] * len(onsets)), latencies


def conflict_source_record(traits: EEGTraits) -> dict:
    """Ground truth of the cingulate source: position, orientation, scalp pattern."""
    head = head_model()
    pattern = acc_pattern(traits)
    return {
        "pos_mni_mm": [float(v) for v in head.acc_pos_mni_mm],
        "pos_head_m": [round(float(v), 6) for v in head.acc_pos_head],
        "ori_head": [round(float(v), 6) for v in acc_orientation(traits)],
        "pattern": channel_weights(pattern / np.max(np.abs(pattern)), head.ch_names),
    }


def conflict_epoch(conflict: str, prediction_error: float, rng: np.random.Generator, *,
                   traits: EEGTraits = EEGTraits(), params: ConflictParams = ConflictParams(),
                   duration_s: float = 1.2, tmin: float = 0.0) -> np.ndarray:
    """One epoch of EEG around a σ-threshold event: the conflict response on eyes-open background.

    No large artifacts are added: this is the cleaned, band-limited kind of
    epoch a classifier is trained on and fed (DESIGN §5).

    Parameters
    ----------
    conflict : {'none', 'slow', 'sudden'}
        The approach's conflict level.
    prediction_error : float
        The operator model's prediction error for the event.
    rng : numpy.random.Generator
        The random source.
    traits : EEGTraits
        The participant (default: a typical one).
    params : ConflictParams
        Response model.
    duration_s : float
        Epoch length in s (1.2 s = 1200 samples, the study's DeepConvNet input).
    tmin : float
        Time of the epoch's first sample relative to the event, s (≤ 0).

    Returns
    -------
    epoch : ndarray of float32, shape (32, round(duration_s * 1000))
        Scalp potentials in V at 1000 Hz.
    """
    if tmin > 0:
        raise ValueError(f"tmin must be ≤ 0 (the epoch must contain the event), not {tmin}")
    n_times = round(duration_s * SFREQ)
    onset = round(-tmin * SFREQ)
    data = simulate_background("task", 2 * n_times, traits, rng)[:, n_times // 2: n_times // 2 + n_times]
    source, _ = conflict_source(np.array([onset]), [conflict], np.array([prediction_error]), n_times, traits, rng,
                                params)
    source.add_to(data)
    return np.ascontiguousarray(data)
