% clean_rawdata's bad-channel detection on one fixture input, under GNU Octave.
%
% Regenerate every fixture of tests/reference/channels/ (from the project root):
%
%     PYTHONPATH=$PWD python tests/reference/channels/make_fixtures.py
%
% which writes each case's input and runs, for each,
%
%     octave-cli -q tests/reference/channels/octave/run_channels.m INPUT.mat FIXTURE.mat REFDIR
%
% INPUT.mat (written by make_fixtures.py): data_uv (channels x samples, single, µV, already
% band-passed as our chain does), srate, labels (comma-separated), X, Y, Z (EEGLAB's
% frame: X to the nose, Y to the left ear, Z up, origin at the head sphere's centre, mm),
% rand_replay (MATLAB's rand stream after rng('default')), ref_commit. REFDIR is a
% checkout of sccn/clean_rawdata (never written).
%
% What runs is clean_artifacts' path with its defaults: clean_flatlines(EEG, 5), then
% clean_drifts(EEG, [0.25 0.75]), the rate rounded, then
% clean_channels(EEG, 0.8, 4, [], 0.5, 50). clean_channels keeps its per-window
% correlations and noise z-scores to itself: it runs from a copy in a temporary folder
% with one line added once the channels to remove are known (before its 75 % check), a
% call to channels_probe.m.
% Its random subsets come from rand.m in this folder (see there).
%
% FIXTURE.mat: the inputs, and flat_mask (clean_flatlines' removals, all channels),
% removed (the channels clean_channels flags, of those after clean_flatlines), ref_error
% (its error message when it refuses to remove them, else empty), corrs
% (channels after clean_flatlines x windows), znoise, noise_taps, drift_taps,
% subsets (50 x subset size, channel indices, 1-based, in draw order), rand_used,
% ref_commit and the SHA-256 of the reference files that ran.

args = argv();
if numel(args) ~= 3
  error('usage: octave-cli -q run_channels.m INPUT.mat FIXTURE.mat REFDIR');
end
[input_file, fixture_file, refdir] = args{:};
here = fileparts(mfilename('fullpath'));

% clean_channels with the probe, in a temporary folder that shadows the original
source = fileread(fullfile(refdir, 'clean_channels.m'));
anchor = [sprintf('\n'), 'removed_channels = removed_channels | noise_mask'';'];  % the statement, not its mention in a comment
if numel(strfind(source, anchor)) ~= 1
  error('clean_channels.m has changed: "%s" is not there exactly once', anchor);
end
probe = [anchor, sprintf('\n'), 'if exist(''znoise'', ''var''), probe_z = znoise; probe_b = B; ', ...
         'else, probe_z = []; probe_b = []; end; channels_probe(corrs, probe_z, probe_b, P, removed_channels);'];
patched = tempname();
mkdir(patched);
fid = fopen(fullfile(patched, 'clean_channels.m'), 'w');
fwrite(fid, strrep(source, anchor, probe));
fclose(fid);

addpath(refdir);
addpath(fullfile(refdir, 'private'));
addpath(here);
addpath(patched);

in = load(input_file);
labels = strsplit(in.labels, ',');
EEG = struct('data', double(in.data_uv), 'srate', double(in.srate), 'nbchan', size(in.data_uv, 1), ...
             'pnts', size(in.data_uv, 2), 'trials', 1, 'xmin', 0, 'event', [], 'etc', struct());
EEG.chanlocs = struct('labels', labels, 'X', num2cell(double(in.X(:)')), 'Y', num2cell(double(in.Y(:)')), ...
                      'Z', num2cell(double(in.Z(:)')));

flat_eeg = clean_flatlines(EEG, 5);
if isfield(flat_eeg.etc, 'clean_channel_mask')
  flat_mask = ~flat_eeg.etc.clean_channel_mask;
else
  flat_mask = false(1, EEG.nbchan);
end
drift_eeg = clean_drifts(flat_eeg, [0.25 0.75]);
drift_taps = drift_eeg.etc.clean_drifts_kernel;
drift_eeg.srate = round(drift_eeg.srate);

global RAND_REPLAY RAND_NEXT PROBE
RAND_REPLAY = double(in.rand_replay(:));
RAND_NEXT = 1;
PROBE = [];
% clean_channels refuses (an error) to remove more than 75 % of the channels; clean_artifacts
% then falls back to clean_channels_nolocs. The fixture keeps the error and what it would
% have removed.
try
  clean_channels(drift_eeg, 0.8, 4, [], 0.5, 50);
  ref_error = '';
catch err
  ref_error = err.message;
end
rmdir(patched, 's');
if isempty(PROBE)
  error('clean_channels stopped before its results were probed: %s', ref_error);
end

% the subsets, from the rows each reconstruction matrix predicts from; clean_channels
% draws the subset of the last matrix first
n = drift_eeg.nbchan;
blocks = size(PROBE.projectors, 2) / n;
subsets = [];
for k = blocks:-1:1
  rows = find(any(PROBE.projectors(:, (k - 1) * n + (1:n)) ~= 0, 2))';
  subsets(end + 1, :) = rows;
end

files = {'clean_flatlines.m', 'clean_drifts.m', 'clean_channels.m', 'private/design_fir.m', ...
         'private/design_kaiser.m', 'private/window_func.m', 'private/filtfilt_fast.m', ...
         'private/filter_fast.m', 'private/sphericalSplineInterpolate.m'};
ref_files = strjoin(files, ',');
ref_sha256 = strjoin(cellfun(@(f) hash('sha256', fileread(fullfile(refdir, f))), files, 'UniformOutput', false), ',');

data_uv = in.data_uv; srate = in.srate; labels = in.labels; X = in.X; Y = in.Y; Z = in.Z;
pos_head_m = in.pos_head_m; rand_replay = in.rand_replay; ref_commit = in.ref_commit; case_name = in.case_name;
description = in.description;
corrs = PROBE.corrs; znoise = PROBE.znoise; noise_taps = PROBE.noise_taps;
removed = double(PROBE.removed(:)'); flat_mask = double(flat_mask(:)'); rand_used = RAND_NEXT - 1;
octave_version = OCTAVE_VERSION;
save('-v7', fixture_file, 'data_uv', 'srate', 'labels', 'X', 'Y', 'Z', 'pos_head_m', 'rand_replay', ...
     'ref_commit', 'case_name', 'description', 'flat_mask', 'removed', 'corrs', 'znoise', 'noise_taps', ...
     'drift_taps', 'subsets', 'rand_used', 'ref_error', 'ref_files', 'ref_sha256', 'octave_version');
