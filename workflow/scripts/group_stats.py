"""Rule ``group_stats``: the study's repeated-measures ANOVAs and post-hoc tests (Snakemake's script)."""

from pathlib import Path

import pandas as pd

from pipeline.logs import job_log
from stats.group import run_group_stats

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    table = pd.read_csv(job.input.exclusions, sep="\t", dtype=str, keep_default_na=False)
    eeg = {(row.participant, row.condition): row.reason for row in table.itertuples() if row.scope == "eeg"}
    run_group_stats(job.input.bandpower, job.input.behaviour, Path(job.output.summary).parent, job.params.excluded,
                    job.params.stage, behaviour_samples_tsv=job.input.samples, eeg_exclusions=eeg)
