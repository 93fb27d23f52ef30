# The default manifest: the bundled simulated dataset (quick preset).
#
# `neuroadapt check-manifest` validates this file and says what it will process;
# `neuroadapt run` (or `snakemake --cores 2`) generates the data below when they
# are missing and then runs the workflow on them. To process your own
# recordings, copy this file, drop the `simulate:` block and point
# `dataset.root` and the recording paths at your files (see README.md).

dataset:
  root: data/simulated-quick                   # relative to this file's folder
  derivatives: data/simulated-quick/derivatives

simulate:                                      # generate the dataset when it is missing
  preset: quick
  seed: 42

# Recording paths are relative to dataset.root. No participant is marked
# excluded: the pipeline must find corrupted recordings by itself.
participants:
  - id: "01"
    recordings:
      eyesopen:   {eeg: sub-01/eeg/sub-01_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-01/eeg/sub-01_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-01/eeg/sub-01_task-singularity_acq-openloop_eeg.vhdr, robot: sub-01/beh/sub-01_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-01/eeg/sub-01_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-01/beh/sub-01_task-singularity_acq-closedloop_robot.mcap}
  - id: "02"
    recordings:
      eyesopen:   {eeg: sub-02/eeg/sub-02_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-02/eeg/sub-02_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-02/eeg/sub-02_task-singularity_acq-openloop_eeg.vhdr, robot: sub-02/beh/sub-02_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-02/eeg/sub-02_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-02/beh/sub-02_task-singularity_acq-closedloop_robot.mcap}
  - id: "03"
    recordings:
      eyesopen:   {eeg: sub-03/eeg/sub-03_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-03/eeg/sub-03_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-03/eeg/sub-03_task-singularity_acq-openloop_eeg.vhdr, robot: sub-03/beh/sub-03_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-03/eeg/sub-03_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-03/beh/sub-03_task-singularity_acq-closedloop_robot.mcap}
  - id: "04"
    recordings:
      eyesopen:   {eeg: sub-04/eeg/sub-04_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-04/eeg/sub-04_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-04/eeg/sub-04_task-singularity_acq-openloop_eeg.vhdr, robot: sub-04/beh/sub-04_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-04/eeg/sub-04_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-04/beh/sub-04_task-singularity_acq-closedloop_robot.mcap}
  - id: "05"
    recordings:
      eyesopen:   {eeg: sub-05/eeg/sub-05_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-05/eeg/sub-05_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-05/eeg/sub-05_task-singularity_acq-openloop_eeg.vhdr, robot: sub-05/beh/sub-05_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-05/eeg/sub-05_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-05/beh/sub-05_task-singularity_acq-closedloop_robot.mcap}

questionnaire: phenotype/questionnaire.tsv     # relative to dataset.root

# The analysis parameters. Every value below is the default (the study's value
# where the study gives one, see pipeline/parameters.py); uncomment a line to
# change it.
# parameters:
#   resample: {sfreq: 250.0}                   # Hz
#   bandpass: {l_freq: 2.0, h_freq: 50.0}      # Hz
#   bad_channels: {flatline_s: 5.0, correlation: 0.8, line_noise_z: 4.0}
#   asr: {cutoff: 20.0}                        # burst criterion, standard deviations
#   ica: {method: picard, random_state: 97}
#   adjust: {epoch_s: 5.0}                     # s
#   epochs: {tmin: 0.0, tmax: 0.4, n_segments: 3}   # s after each marker; thirds T1-T3
#   bands: {delta: [2.0, 4.0], theta: [4.0, 8.0], alpha: [8.0, 13.0], beta: [13.0, 30.0]}   # Hz
#   channel: Fz
