"""The neuroadapt workflow: per recording, then per participant, then the group.

Run it with ``neuroadapt run`` (which validates the manifest first) or directly::

    snakemake --cores 2 --keep-going [--config manifest=my_manifest.yaml]

The manifest (default ``data_manifest.yaml`` in the working directory) says
what to process; every rule is per recording, so one that fails stops only
the jobs downstream of it (with ``--keep-going``, which ``neuroadapt run``
passes). The stages' code lives in the ``pipeline`` package; each rule is a
thin call of its ``run_<stage>`` function.
"""

import json
import sys
from pathlib import Path

# The package beside this Snakefile, whether or not it is installed.
sys.path.insert(0, workflow.basedir)

from threadpoolctl import threadpool_limits

from pipeline.io.atomic import write_tsv
from pipeline.manifest import ROLES, load_manifest
from pipeline.workflow import group_output, recording_output, simulation_truth

# Jobs with a `run:` block share this process; one BLAS/OpenMP thread each keeps two of
# them on two cores from oversubscribing the machine.
threadpool_limits(1)

MANIFEST = load_manifest(config.get("manifest", "data_manifest.yaml"))
PARAMS = MANIFEST.parameters

#: The conditions with a robot log.
TASK_ROLES = ("openloop", "closedloop")
#: The study's figures.
FIGURES = ("fig4", "fig5", "fig6", "fig7", "fig8")

#: EEG file of every recording to process, by (participant, role).
EEG_INPUTS = {(participant.id, recording.role): str(recording.eeg)
              for participant, recording in MANIFEST.recordings() if recording.eeg is not None}
#: Robot log of every task recording, by (participant, role).
ROBOT_INPUTS = {(participant.id, recording.role): str(recording.robot)
                for participant, recording in MANIFEST.recordings() if recording.robot is not None}
#: Task recordings with both EEG and a robot log: the units of the EEG analysis.
TASK_UNITS = [key for key in ROBOT_INPUTS if key in EEG_INPUTS]
#: Participants the manifest excludes, with the reason.
EXCLUDED = {participant.id: participant.exclude for participant in MANIFEST.participants if participant.exclude}
#: The ICA override entry of every recording that has one, by (participant, role).
OVERRIDES = {(participant.id, recording.role): recording.ica_override
             for participant, recording in MANIFEST.recordings() if recording.ica_override is not None}


def benchmark(rule_name, per_recording=True):
    """Where Snakemake records a job's wall time and peak memory (benchmarks/bench_workflow.py reads them)."""
    name = "sub-{participant}_acq-{role}.tsv" if per_recording else "group.tsv"
    return group_output(MANIFEST, f"benchmarks/{rule_name}/{name}")


def ica_override(participant, role):
    """A recording's own entry of its participant's ICA override file, or None.

    The entry itself, not the file, is the clean rule's param: Snakemake compares params by
    their repr, so editing one role's entry reruns that recording's cleaning and no other.
    """
    return OVERRIDES.get((participant, role))

wildcard_constraints:
    participant="|".join(sorted({participant for participant, _ in EEG_INPUTS})) or "(?!)",
    role="|".join(ROLES),


# Cheap bookkeeping rules run where Snakemake runs, not as cluster jobs.
localrules: all, exclusions, rl_table


rule all:
    default_target: True
    input:
        group_output(MANIFEST, "report.html"),


include: "workflow/rules/simulate.smk"
include: "workflow/rules/import.smk"
include: "workflow/rules/clean.smk"
include: "workflow/rules/epochs.smk"
include: "workflow/rules/group.smk"


onsuccess:
    outputs = MANIFEST.derivatives / "neuroadapt"
    print("\nneuroadapt: done. Outputs:")
    for what in ("report.html", "group/stats/summary.md", "group/bandpower.tsv", "group/behaviour.tsv",
                 "group/dipoles.tsv", "figures/"):
        print(f"  {outputs / what}")
