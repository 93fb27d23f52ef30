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
#   resample: {sfreq: 250.0, min_sfreq: 100.0, method: polyphase}
#   bandpass: {l_freq: 2.0, h_freq: 50.0, fir_design: firwin}
#   bad_channels: {flatline_s: 5.0, flat_jitter_uv: 4.440892098500626e-15, flat_amplitude_ratio: null,
#     highpass_band_hz: [0.25, 0.75], highpass_attenuation_db: 80.0,
#     correlation: 0.8, correlation_window_s: 5.0, max_bad_time: 0.5, ransac_samples: 50, ransac_fraction: 0.25,
#     ransac_seed: 5489, line_noise_z: 4.0, noise_band_hz: [45.0, 50.0], noise_fir_order: 100, noise_min_sfreq: 100.0,
#     noise_statistic: recording, min_channels: 4, max_bad_share: 0.5}
#   asr: {cutoff: 20.0, calibration_z_range: [null, 5.5], calibration_max_bad_channels: 0.075,
#     calibration_window_s: 1.0, min_clean_calibration_s: 0.0, threshold_window_s: 0.5, window_overlap: 0.66,
#     min_clean_fraction: 0.25, max_dropout_fraction: 0.1, maxmem_mb: 64.0, line_freq_hz: null,
#     line_notch_width_hz: 2.0, processing_window_s: 0.5, max_dims: 0.66, burst_rejection: true,
#     window_criterion: 0.25, window_criterion_z_range: [null, 7.0]}
#   ica: {method: picard, random_state: 97, max_iter: 500, fit_data: after_asr, rank_tol: 1.0e-06, min_samples_per_weight: 20.0,
#     fit_samples_per_weight: null, density: numpy}
#   adjust: {epoch_s: 5.0, mev_trim_fraction: 0.01, mev_trim_min_epochs: 100, gdsf_neighbours: 10, gdsf_sphere_radius: 85.0,
#     gdsf_normalise_weights: false, gdsf_skip_last_channel: true, em_stop: 0.0001, em_init_margin: 0.01, em_max_iter: 100000}
#   epochs: {tmin: 0.0, tmax: 0.4, n_segments: 3, segment_span: trials, alignment_tolerance_s: 0.05}
#   psd: {method: spectopo, winsize: null, overlap: 0, freqfac: 1, window: hamming, n_fft: 250, mt_bandwidth: 5.0,
#     fmin: 1.0, fmax: 50.0, band_average: db, epochs_per_chunk: 500}
#   stats: {alpha: 0.05}
#   bands:
#     delta: [2.0, 4.0]
#     theta: [4.0, 8.0]
#     alpha: [8.0, 13.0]
#     beta: [13.0, 30.0]
#   channel: Fz
#   dipoles:
#     talairach_variant: other
#     sphere_radii_mm: [71.0, 72.0, 79.0, 85.0]
#     sphere_sigmas: [0.33, 1.0, 0.0042, 0.33]
#     acc_region: atlas
#     acc_brodmann_areas: [24, 32, 33]
#     acc_gyrus: Anterior Cingulate
#     acc_search_mm: 5.0
#     acc_abs_x_mm: 15.0
#     acc_y_mm: [-10.0, 45.0]
#     acc_z_mm: [-5.0, 45.0]
#     max_rv: 0.15
#   figures:
#     star_levels: [0.05, 0.005, 0.0005]
#     action_bounds: [0.35, 0.45]
#     dpi: 150
#   screen: {window_s: 1.0, max_rms_uv: 100.0, min_rms_uv: 0.1, max_bad_share: 0.5}
#   robot_log: {derivative_window_s: 0.1, derivative_polyorder: 3}
