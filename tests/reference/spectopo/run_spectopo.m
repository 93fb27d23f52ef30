% RUN_SPECTOPO  EEGLAB's spectopo on neuroadapt's parity inputs, both of its branches.
%
% Usage (from the project root; python tests/reference/spectopo/make_fixtures.py calls it):
%   octave-cli -q tests/reference/spectopo/run_spectopo.m EEGLAB_ROOT IN_DIR OUT_DIR CASE...
%
% Each IN_DIR/CASE_input.mat holds epochs (channels x frames x epochs, uV), srate,
% band edges (bands: n x 2, Hz) and, for cases with a baseline, baseline epochs.
% OUT_DIR/CASE_spectopo.mat receives, for branch B in {pwelch, spec}:
%   spec_B, freqs_B            spectopo's output (dB of uV^2/Hz), frequencies (Hz)
%   bands_B                    mean of spec_B over the bins in [low, high) (last band: [low, high])
%   base_spec_B, base_bands_B  the same for the baseline epochs (cases with a baseline)
% The pwelch branch is the one MATLAB with the Signal Processing Toolbox takes (this
% folder's toolbox/license.m says the toolbox is there, and pwelch('R12+') sets the
% signal package's pwelch to MATLAB's conventions: its native mode removes the mean of
% the data and reads the overlap as a fraction); the spec branch is Octave's own.
args = argv();
eeglab_root = args{1}; in_dir = args{2}; out_dir = args{3}; cases = args(4:end);
pkg load signal
addpath(genpath(fullfile(eeglab_root, 'functions')));
here = fileparts(mfilename('fullpath'));
shim = fullfile(here, 'toolbox');

function means = band_means(spec, freqs, bands)
    means = zeros(size(spec, 1), size(bands, 1));
    top = max(bands(:, 2));
    for b = 1:size(bands, 1)
        sel = freqs >= bands(b, 1) & (freqs < bands(b, 2) | (bands(b, 2) == top & freqs == bands(b, 2)));
        means(:, b) = mean(spec(:, sel), 2);
    end
end

for k = 1:numel(cases)
    name = cases{k};
    in = load(fullfile(in_dir, [name '_input.mat']));
    out = struct();
    for branch = {'spec', 'pwelch'}
        b = branch{1};
        if strcmp(b, 'pwelch'), addpath(shim); pwelch('R12+'); end
        data = double(in.epochs);
        [spec, freqs] = spectopo(data, size(data, 2), double(in.srate), 'plot', 'off', 'verbose', 'off');
        freqs = freqs(:)';
        out.(['spec_' b]) = spec;
        out.(['freqs_' b]) = freqs;
        out.(['bands_' b]) = band_means(spec, freqs, in.bands);
        if isfield(in, 'baseline')
            base = double(in.baseline);
            [bspec, ~] = spectopo(base, size(base, 2), double(in.srate), 'plot', 'off', 'verbose', 'off');
            out.(['base_spec_' b]) = bspec;
            out.(['base_bands_' b]) = band_means(bspec, freqs, in.bands);
        end
        if strcmp(b, 'pwelch'), rmpath(shim); pwelch([]); end
    end
    out.octave_version = OCTAVE_VERSION;
    save('-v7', fullfile(out_dir, [name '_spectopo.mat']), '-struct', 'out');
end
