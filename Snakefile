"""The neuroadapt workflow: per recording, then per participant, then the group.

Run it with ``neuroadapt run`` (which validates the manifest first) or directly::

    snakemake --cores 2 --keep-going [--config manifest=my_manifest.yaml]

The manifest (default ``data_manifest.yaml`` in the working directory) says
what to process; every rule is per recording, so one that fails stops only
the jobs downstream of it (with ``--keep-going``, which ``neuroadapt run``
passes). The stages' code lives in the ``pipeline`` package; each rule is a
thin call of its ``run_<stage>`` function.
"""

import sys

# The package beside this Snakefile, whether or not it is installed.
sys.path.insert(0, workflow.basedir)

from pipeline.manifest import ROLES, load_manifest
from pipeline.workflow import recording_output

MANIFEST = load_manifest(config.get("manifest", "data_manifest.yaml"))

#: EEG file of every recording to process, by (participant, role).
EEG_INPUTS = {(participant.id, recording.role): str(recording.eeg)
              for participant, recording in MANIFEST.recordings() if recording.eeg is not None}

wildcard_constraints:
    participant="|".join(sorted({participant for participant, _ in EEG_INPUTS})) or "(?!)",
    role="|".join(ROLES),


rule all:
    default_target: True
    input:
        [recording_output(MANIFEST, "desc-import_eeg.fif", participant, role) for participant, role in EEG_INPUTS],


include: "workflow/rules/simulate.smk"
include: "workflow/rules/import.smk"
