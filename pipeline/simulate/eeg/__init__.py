"""The simulated 32-channel EEG: head model, background, conflict source, artifacts, BIDS output."""

from pipeline.simulate.eeg.bids import write_recording
from pipeline.simulate.eeg.conflict import ConflictParams, conflict_epoch
from pipeline.simulate.eeg.recording import SimulationParams, simulate_recording
from pipeline.simulate.eeg.traits import EEGTraits, draw_eeg_traits

__all__ = ["ConflictParams", "EEGTraits", "SimulationParams", "conflict_epoch", "simulate_recording",
           "draw_eeg_traits", "write_recording"]
