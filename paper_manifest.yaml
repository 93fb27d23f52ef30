# The study-sized simulated dataset: `neuroadapt run --preset paper` runs the whole study on it.
#
# The `paper` preset (pipeline/simulate/presets.py) is the study's size: 14 participants (two with
# corrupted EEG), 1-minute baselines, 15-minute open-loop and closed-loop conditions, 100 closed-loop
# trials. The workflow simulates it into `data/simulated-paper/` when it is missing, then takes it
# through every stage with the study's parameters (data_manifest.yaml lists them, commented).

dataset:
  root: data/simulated-paper                   # relative to this file's folder
  derivatives: data/simulated-paper/derivatives

simulate:                                      # generate the dataset when it is missing
  preset: paper
  seed: 42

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
  - id: "06"
    recordings:
      eyesopen:   {eeg: sub-06/eeg/sub-06_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-06/eeg/sub-06_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-06/eeg/sub-06_task-singularity_acq-openloop_eeg.vhdr, robot: sub-06/beh/sub-06_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-06/eeg/sub-06_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-06/beh/sub-06_task-singularity_acq-closedloop_robot.mcap}
  - id: "07"
    recordings:
      eyesopen:   {eeg: sub-07/eeg/sub-07_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-07/eeg/sub-07_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-07/eeg/sub-07_task-singularity_acq-openloop_eeg.vhdr, robot: sub-07/beh/sub-07_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-07/eeg/sub-07_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-07/beh/sub-07_task-singularity_acq-closedloop_robot.mcap}
  - id: "08"
    recordings:
      eyesopen:   {eeg: sub-08/eeg/sub-08_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-08/eeg/sub-08_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-08/eeg/sub-08_task-singularity_acq-openloop_eeg.vhdr, robot: sub-08/beh/sub-08_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-08/eeg/sub-08_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-08/beh/sub-08_task-singularity_acq-closedloop_robot.mcap}
  - id: "09"
    recordings:
      eyesopen:   {eeg: sub-09/eeg/sub-09_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-09/eeg/sub-09_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-09/eeg/sub-09_task-singularity_acq-openloop_eeg.vhdr, robot: sub-09/beh/sub-09_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-09/eeg/sub-09_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-09/beh/sub-09_task-singularity_acq-closedloop_robot.mcap}
  - id: "10"
    recordings:
      eyesopen:   {eeg: sub-10/eeg/sub-10_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-10/eeg/sub-10_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-10/eeg/sub-10_task-singularity_acq-openloop_eeg.vhdr, robot: sub-10/beh/sub-10_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-10/eeg/sub-10_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-10/beh/sub-10_task-singularity_acq-closedloop_robot.mcap}
  - id: "11"
    recordings:
      eyesopen:   {eeg: sub-11/eeg/sub-11_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-11/eeg/sub-11_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-11/eeg/sub-11_task-singularity_acq-openloop_eeg.vhdr, robot: sub-11/beh/sub-11_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-11/eeg/sub-11_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-11/beh/sub-11_task-singularity_acq-closedloop_robot.mcap}
  - id: "12"
    recordings:
      eyesopen:   {eeg: sub-12/eeg/sub-12_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-12/eeg/sub-12_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-12/eeg/sub-12_task-singularity_acq-openloop_eeg.vhdr, robot: sub-12/beh/sub-12_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-12/eeg/sub-12_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-12/beh/sub-12_task-singularity_acq-closedloop_robot.mcap}
  - id: "13"
    recordings:
      eyesopen:   {eeg: sub-13/eeg/sub-13_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-13/eeg/sub-13_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-13/eeg/sub-13_task-singularity_acq-openloop_eeg.vhdr, robot: sub-13/beh/sub-13_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-13/eeg/sub-13_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-13/beh/sub-13_task-singularity_acq-closedloop_robot.mcap}
  - id: "14"
    recordings:
      eyesopen:   {eeg: sub-14/eeg/sub-14_task-rest_acq-eyesopen_eeg.vhdr}
      eyesclosed: {eeg: sub-14/eeg/sub-14_task-rest_acq-eyesclosed_eeg.vhdr}
      openloop:   {eeg: sub-14/eeg/sub-14_task-singularity_acq-openloop_eeg.vhdr, robot: sub-14/beh/sub-14_task-singularity_acq-openloop_robot.mcap}
      closedloop: {eeg: sub-14/eeg/sub-14_task-singularity_acq-closedloop_eeg.vhdr, robot: sub-14/beh/sub-14_task-singularity_acq-closedloop_robot.mcap}

questionnaire: phenotype/questionnaire.tsv     # relative to dataset.root
