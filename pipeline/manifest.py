"""The data manifest (kept importable here; the code lives in :mod:`pipeline.config`).

See :mod:`pipeline.config` for the manifest's format.
"""

from __future__ import annotations

from pipeline.config.check import load_manifest
from pipeline.config.describe import describe_manifest
from pipeline.config.model import (
    DEFAULT_SIMULATION_SEED, ROLES, SIMULATION_PRESETS, TASK_ROLES, ComponentOverride, Manifest, ManifestError,
    Participant, Recording, Simulation,
)

__all__ = ["DEFAULT_SIMULATION_SEED", "ROLES", "SIMULATION_PRESETS", "TASK_ROLES", "ComponentOverride", "Manifest",
           "ManifestError", "Participant", "Recording", "Simulation", "describe_manifest", "load_manifest"]
