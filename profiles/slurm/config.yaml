# Snakemake profile for a SLURM cluster: `snakemake --profile profiles/slurm`
# (add `--config manifest=FILE` for another manifest). Needs the executor plugin:
# `pip install -e ".[slurm]"` (snakemake-executor-plugin-slurm).
#
# Each rule (or group of rules, below) is one SLURM job; the resources below are what a paper-size
# recording (15 min, 32 channels, 1000 Hz) needs, from the jobs' benchmark
# records (benchmarks/bench_workflow.py), with headroom.
#
# What a site edits is marked "SITE:"; everything else works as it is on any
# SLURM, with or without an accounting database (slurmdbd).
executor: slurm
jobs: 100                      # jobs queued at once
keep-going: true               # a failing participant fails alone
rerun-incomplete: true         # a job killed by its time limit is redone
latency-wait: 60               # shared file systems show new files late
retries: 1                     # a job that fails (node failure, scancel) is submitted once more
scheduler: greedy              # Snakemake's ILP scheduler can deadlock its SIGTERM handler

# Job status from squeue: it works with or without an accounting database (sacct
# needs slurmdbd). squeue forgets a finished job after the cluster's MinJobAge
# (SLURM's default 300 s), far longer than the interval between status checks.
# SITE: with slurmdbd you may prefer `sacct`, which also reports finished jobs' use.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 5

# Account: none is given, so the plugin tries once, at the start, to guess one from
# sacct (a warning where there is no slurmdbd) and then submits without one, which
# a cluster without accounting accepts. SITE: where jobs must be charged to an
# account, set `slurm_account: <your account>` under default-resources.

# Job groups: a recording's import (with its screening) and cleaning are one SLURM job, and a
# task recording's epochs and spectra another, so each job is mostly computation
# rather than the start-up every SLURM job pays (queueing, srun, Python and the
# workflow parsed anew: about 5-10 s each) and the wait for the next status check.
# The group stages run as one job too. A group job asks for the most memory of its
# jobs and the sum of their run times (benchmarks/bench_slurm.py measures the effect).
groups:
  import_raw: recording
  clean: recording
  score: recording
  epochs: spectra
  psd: spectra
  group_tables: group
  group_stats: group
  dipoles: group
  figures: group
  validation: group
  report: group

default-resources:
  # SITE: `slurm_partition: <name>` here to leave the cluster's default partition.
  mem_mb: 2000
  runtime: 20                  # minutes
  cpus_per_task: 1
set-resources:
  simulate_first_half:         # a participant's baselines and open loop (the simulation's jobs are not grouped:
    mem_mb: 2500               # the first halves run while the classifier trains)
  simulate_closed_loop:
    mem_mb: 2500
  train_conflict_net:
    mem_mb: 3000
    runtime: 30
    cpus_per_task: 2
  clean:
    mem_mb: 4000
    runtime: 30
  dipoles:
    mem_mb: 3000
    runtime: 30
  group_tables:
    mem_mb: 6000
  group_stats:
    mem_mb: 6000
    runtime: 30
  figures:
    mem_mb: 3000
  report:
    mem_mb: 4000
    cpus_per_task: 2
set-threads:
  train_conflict_net: 2        # one thread or two, the same weights
  report: 2                    # processes drawing the recordings' sections
