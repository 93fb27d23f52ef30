"""The ring buffer of the EEG inlet and the epoch cutter that reads it.

The loop pushes every chunk the EEG inlet delivers into a :class:`RingBuffer`
(data with their LSL timestamps) and every epoch marker into an
:class:`EpochCutter`; as soon as the buffer holds an epoch's last sample the
cutter hands the epoch out. The epoch is placed as an offline epoch of the
same marker is (``mne.Epochs``): the marker's sample is the one nearest its
timestamp, and the epoch runs from ``round(tmin · sfreq)`` samples after it
for ``n_samples`` samples.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

logger = logging.getLogger(__name__)


class RingBuffer:
    """The last ``capacity`` samples of a multichannel stream, with their timestamps.

    Parameters
    ----------
    n_channels : int
        Channels of the stream.
    capacity : int
        Samples kept (older ones are overwritten).
    dtype : numpy dtype
        How samples are kept (the stream's own type: float32 EEG, float64 robot state).
    """

    def __init__(self, n_channels: int, capacity: int, dtype: type = np.float32) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be positive, not {capacity}")
        self.capacity, self.n_channels = capacity, n_channels
        self._data = np.zeros((capacity, n_channels), dtype=dtype)
        self._times = np.zeros(capacity)
        self.n_total = 0
        """Samples pushed since the start (the absolute index of the next sample)."""

    @property
    def oldest(self) -> int:
        """Absolute index of the oldest sample still held."""
        return max(0, self.n_total - self.capacity)

    @property
    def newest_time(self) -> float:
        """Timestamp of the newest sample (−inf while empty)."""
        return float(self._times[(self.n_total - 1) % self.capacity]) if self.n_total else -np.inf

    def push(self, data: np.ndarray, timestamps: np.ndarray) -> None:
        """Append samples, shape (n, n_channels), with their timestamps, shape (n,)."""
        data = np.asarray(data, dtype=self._data.dtype)
        timestamps = np.asarray(timestamps, dtype=float)
        if data.ndim != 2 or data.shape[1] != self.n_channels or len(data) != len(timestamps):
            raise ValueError(f"expected ({len(timestamps)}, {self.n_channels}) samples, got {data.shape}")
        if len(data) > self.capacity:
            data, timestamps = data[-self.capacity:], timestamps[-self.capacity:]
            self.n_total += len(data) - self.capacity
        slots = (self.n_total + np.arange(len(data))) % self.capacity
        self._data[slots] = data
        self._times[slots] = timestamps
        self.n_total += len(data)

    def times(self, start: int, stop: int) -> np.ndarray:
        """Timestamps of the absolute samples ``start`` … ``stop − 1`` (all still held)."""
        self._check(start, stop)
        return self._times[np.arange(start, stop) % self.capacity]

    def data(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start`` … ``stop − 1`` as (n_channels, stop − start)."""
        self._check(start, stop)
        return self._data[np.arange(start, stop) % self.capacity].T.copy()

    def nearest(self, t: float) -> int | None:
        """Absolute index of the held sample nearest ``t`` (the earlier on a tie); None if ``t`` is not yet covered."""
        if self.n_total == 0 or t > self.newest_time:
            return None
        held = self.times(self.oldest, self.n_total)
        i = int(np.searchsorted(held, t))
        if i == len(held) or (i > 0 and t - held[i - 1] <= held[i] - t):
            i -= 1
        return self.oldest + i

    def _check(self, start: int, stop: int) -> None:
        if not self.oldest <= start <= stop <= self.n_total:
            raise IndexError(f"samples {start}..{stop} are not held (held: {self.oldest}..{self.n_total})")


@dataclass
class PendingEpoch:
    """A marker waiting for its epoch's last sample.

    Attributes
    ----------
    marker_time : float
        The marker's LSL timestamp.
    label : str
        Its label.
    info : dict
        Whatever the caller attached (trial, arrival time, …).
    start : int | None
        Absolute index of the epoch's first sample, once the marker's sample is in the buffer.
    """

    marker_time: float
    label: str
    info: dict[str, Any] = field(default_factory=dict)
    start: int | None = None


@dataclass(frozen=True)
class CutEpoch:
    """An epoch cut from the buffer: ``data`` (n_channels, n_samples) and the timestamp of each sample."""

    marker_time: float
    label: str
    info: dict[str, Any]
    data: np.ndarray
    times: np.ndarray


class EpochCutter:
    """Cuts an epoch per marker as soon as the buffer holds its last sample.

    Parameters
    ----------
    sfreq : float
        The stream's sampling rate (Hz).
    tmin : float
        Start of the epoch relative to the marker (s).
    n_samples : int
        Samples per epoch.
    """

    def __init__(self, sfreq: float, tmin: float, n_samples: int) -> None:
        self.offset = int(round(tmin * sfreq))
        self.n_samples = n_samples
        self.pending: list[PendingEpoch] = []
        self.dropped = 0
        """Epochs dropped because they started before the buffered samples."""

    def add(self, marker_time: float, label: str, **info: Any) -> None:
        """Wait for the epoch of a marker."""
        self.pending.append(PendingEpoch(marker_time, label, dict(info)))

    def ready(self, buffer: RingBuffer) -> list[CutEpoch]:
        """The epochs whose last sample is now in ``buffer``, in marker order (removed from the pending ones).

        An epoch that would start before the buffer's oldest sample (a marker
        too close to the stream's start, or a buffer too short) is dropped
        and counted in :attr:`dropped`, as ``mne.Epochs`` drops epochs that
        do not fit into the recording.
        """
        done = []
        for epoch in list(self.pending):
            if epoch.start is None:
                marker = buffer.nearest(epoch.marker_time)
                if marker is None:
                    continue
                epoch.start = marker + self.offset
            if epoch.start < buffer.oldest:
                logger.warning("the epoch of the %s marker at %.3f s starts before the buffered samples: dropped",
                               epoch.label, epoch.marker_time)
                self.pending.remove(epoch)
                self.dropped += 1
                continue
            stop = epoch.start + self.n_samples
            if stop <= buffer.n_total:
                done.append(CutEpoch(epoch.marker_time, epoch.label, epoch.info, buffer.data(epoch.start, stop),
                                     buffer.times(epoch.start, stop)))
                self.pending.remove(epoch)
        return done
