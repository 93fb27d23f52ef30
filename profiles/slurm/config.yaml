# Snakemake profile for a SLURM cluster: `snakemake --profile profiles/slurm`
# (or `neuroadapt run --profile profiles/slurm`). Needs the executor plugin:
# `pip install -e ".[slurm]"` (snakemake-executor-plugin-slurm).
#
# Each rule is one SLURM job; the resources below are what a paper-size
# recording (15 min, 32 channels, 1000 Hz) needs, measured with
# benchmarks/bench_workflow.py, with headroom. Set `slurm_partition` and
# `slurm_account` for your site.
executor: slurm
jobs: 100                      # jobs queued at once
keep-going: true               # a failing participant fails alone
rerun-incomplete: true         # a job killed by its time limit is redone
latency-wait: 60               # shared file systems show new files late
retries: 1
default-resources:
  slurm_partition: "standard"
  slurm_account: ""
  mem_mb: 2000
  runtime: 20                  # minutes
  cpus_per_task: 1
set-resources:
  simulate:
    mem_mb: 4000
    runtime: 120
    cpus_per_task: 2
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
set-threads:
  simulate: 2
  train_conflict_net: 2
