function channels_probe(corrs, znoise, noise_taps, projectors, removed)
  % Keeps clean_channels' internal results for run_channels.m.
  %
  % run_channels.m runs a copy of clean_channels.m (in a temporary folder)
  % into which it has inserted one call to this function, once the channels
  % to remove are known; this stores the per-window correlations, the noise
  % z-scores, the low-pass that split signal from noise, the RANSAC
  % reconstruction matrices and the channels flagged in the global PROBE.
  global PROBE
  PROBE = struct('corrs', corrs, 'znoise', znoise, 'noise_taps', noise_taps, 'projectors', projectors, 'removed', removed);
end
