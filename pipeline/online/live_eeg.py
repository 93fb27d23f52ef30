"""The EEG generator in real time: the simulator's background and conflict response, chunk by chunk.

:func:`~pipeline.simulate.eeg.recording.simulate_recording` draws a whole
recording at once. Live, samples are wanted a few at a time and the events
that evoke a response arrive while the stream runs, so :class:`LiveEEG`
draws the same background (:func:`~pipeline.simulate.eeg.background.simulate_background`)
in blocks joined by a power-preserving cross-fade (sin/cos weights, so the
variance of the independent blocks' sum stays that of one block), and adds
each event's cingulate response (:func:`~pipeline.simulate.eeg.conflict.conflict_source`)
from its onset sample on. Like the closed loop's epochs
(:func:`~pipeline.simulate.eeg.conflict.conflict_epoch`), it has no large
artifacts: the classifier is trained on and fed clean epochs.
"""

from __future__ import annotations

import logging

import numpy as np

from pipeline.simulate.eeg.background import simulate_background
from pipeline.simulate.eeg.conflict import ConflictParams, conflict_source
from pipeline.simulate.eeg.head import SFREQ, head_model
from pipeline.simulate.eeg.traits import EEGTraits

logger = logging.getLogger(__name__)


class LiveEEG:
    """32-channel EEG at 1000 Hz, read in chunks, with conflict responses added at given samples.

    Parameters
    ----------
    traits : EEGTraits
        The participant.
    rng : numpy.random.Generator
        Background and response variability.
    block_samples : int
        Samples of background drawn at once (its lowest frequency is 1/block).
    overlap_samples : int
        Samples over which two blocks cross-fade.
    params : ConflictParams
        The conflict response model.
    """

    def __init__(self, traits: EEGTraits, rng: np.random.Generator, *, block_samples: int = 4000,
                 overlap_samples: int = 200, params: ConflictParams = ConflictParams()) -> None:
        if not 0 < overlap_samples < block_samples:
            raise ValueError("overlap_samples must lie between 0 and block_samples")
        self.traits, self.rng, self.params = traits, rng, params
        self.block, self.overlap = block_samples, overlap_samples
        self.n_channels = len(head_model().ch_names)
        self.n_read = 0
        """Samples read so far (the absolute index of the next one)."""
        phase = (np.arange(overlap_samples) + 0.5) / overlap_samples * (np.pi / 2)
        self._fade_in, self._fade_out = np.sin(phase).astype(np.float32), np.cos(phase).astype(np.float32)
        first = simulate_background("task", block_samples + overlap_samples, traits, rng)
        self._ready, self._tail = first[:, :block_samples], first[:, block_samples:]
        self._evoked = np.zeros((self.n_channels, 0), dtype=np.float32)

    def _extend(self) -> None:
        """Draw the next block and join it to the background not yet read."""
        block = simulate_background("task", self.block + self.overlap, self.traits, self.rng)
        joined = self._tail * self._fade_out + block[:, :self.overlap] * self._fade_in
        self._ready = np.concatenate([self._ready, joined, block[:, self.overlap:self.block]], axis=1)
        self._tail = block[:, self.block:]

    def add_event(self, onset: int, conflict: str, prediction_error: float) -> None:
        """Add the response to an event at absolute sample ``onset`` (the part before ``n_read`` is lost)."""
        n = round(self.params.window_s * SFREQ)
        source, _ = conflict_source(np.array([0]), [conflict], np.array([prediction_error]), n, self.traits,
                                    self.rng, self.params)
        response = np.zeros((self.n_channels, n), dtype=np.float32)
        source.add_to(response)
        skip = max(self.n_read - onset, 0)
        if skip:
            logger.warning("an event at sample %d came %d samples late; its response starts late", onset, skip)
        start = onset + skip - self.n_read
        stop = start + n - skip
        if stop > self._evoked.shape[1]:
            self._evoked = np.pad(self._evoked, ((0, 0), (0, stop - self._evoked.shape[1])))
        self._evoked[:, start:stop] += response[:, skip:]

    def read(self, n: int) -> np.ndarray:
        """The next ``n`` samples, shape (32, n), float32, V."""
        while self._ready.shape[1] < n:
            self._extend()
        out, self._ready = self._ready[:, :n], self._ready[:, n:]
        k = min(n, self._evoked.shape[1])
        if k:
            out = out.copy()
            out[:, :k] += self._evoked[:, :k]
            self._evoked = self._evoked[:, k:]
        self.n_read += n
        return out
