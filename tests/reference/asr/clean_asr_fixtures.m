% Reference outputs of clean_rawdata's clean_asr for tests/test_reference_asr.py.
%
% Regenerate every ASR fixture (inputs, then this script) from the project root with
%     python tests/reference/asr/make_fixtures.py
% which runs, once the inputs are written,
%     CLEAN_RAWDATA=/work/ref/sccn+clean_rawdata ASR_OUT=tests/reference/asr/reference \
%         octave-cli -q tests/reference/asr/clean_asr_fixtures.m
%
% It calls clean_asr as clean_artifacts (EEGLAB's pop_clean_rawdata dialog) does with the study's
% burst criterion: clean_asr(EEG, 20, [], [], [], 0.075, [-Inf 5.5], [], [], false, 64), on a
% minimal EEG struct, for each input in inputs/, and stores in reference/<name>.mat the part
% clean_asr removed (input - output, single precision) or its error message, and the reference's commit. Octave has no yulewalk: octave/yulewalk.m returns
% coefficients computed in Python (make_fixtures.py).

here = fileparts(mfilename('fullpath'));
ref = getenv('CLEAN_RAWDATA');
if isempty(ref), ref = '/work/ref/sccn+clean_rawdata'; end
out = getenv('ASR_OUT');   % the folder the outputs go to
if isempty(out), out = fullfile(here, 'reference'); end
addpath(fullfile(here, 'octave'));   % the yulewalk stand-in, found before anything else
addpath(ref);
addpath(fullfile(ref, 'private'));   % clean_asr's helpers (fit_eeg_distribution, block_geometric_median, ...)
pkg load signal;
addpath(fullfile(here, 'octave'));   % ahead of the signal package again

[status, commit] = system(sprintf('git -C "%s" rev-parse HEAD', ref));
if status ~= 0, commit = getenv('CLEAN_RAWDATA_COMMIT'); end
files = dir(fullfile(here, 'inputs', '*.mat'));
for k = 1:numel(files)
    [~, name] = fileparts(files(k).name);
    input = load(fullfile(here, 'inputs', files(k).name));
    if isfield(input, 'crop_of')   % a fixture cut from another one's input
        source = load(fullfile(here, 'inputs', [input.crop_of '.mat']));
        input.data_uv = source.data_uv(:, 1:input.n_samples);
        input.sfreq = source.sfreq;
        input.ch_names = source.ch_names;
    end
    x = double(input.data_uv);
    EEG = struct('data', x, 'srate', double(input.sfreq), 'nbchan', size(x, 1), 'pnts', size(x, 2), ...
                 'trials', 1, 'xmin', 0, 'event', [], 'urevent', [], 'etc', struct(), ...
                 'chanlocs', struct('labels', strsplit(input.ch_names, ',')));
    result = struct('clean_rawdata_commit', strtrim(commit), 'octave_version', OCTAVE_VERSION);
    tic;
    try
        clean = clean_asr(EEG, 20, [], [], [], 0.075, [-Inf 5.5], [], [], false, 64);
        result.seconds = toc;
        result.removed_uv = single(x - clean.data);
        printf('%s: %d x %d, %.1f s, variance of the removed part %.3g %% of the input''s\n', name, ...
               size(x, 1), size(x, 2), result.seconds, 100 * sum(var(x - clean.data, 0, 2)) / sum(var(x, 0, 2)));
    catch err
        % clean_artifacts catches this and returns the recording without ASR
        result.error = err.message;
        printf('%s: clean_asr failed: %s\n', name, err.message);
    end
    save('-v7', fullfile(out, [name '.mat']), '-struct', 'result');
end
