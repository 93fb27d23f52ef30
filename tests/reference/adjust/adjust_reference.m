function adjust_reference(input_mat, output_json, ref_root, epoch_pnts)
% Run SASICA's ADJUST(EEG) on one fixture input and write every output to JSON.
%
% Regenerate all ADJUST fixtures from the project root with
%   python tests/reference/adjust/make_fixtures.py
% which writes the inputs (*.mat) and calls, for each of them,
%   octave-cli -q --eval "addpath('tests/reference/adjust'); adjust_reference('IN.mat', 'OUT.json', '/work/ref', EPOCH_PNTS)"
%
% ref_root holds the reference repositories (sccn+eeglab, dnacombo+SASICA). The
% input .mat carries: data (channels x pnts x trials, single or double),
% srate, icaweights, icasphere, icawinv, labels (comma-separated), and either
% chanlocs_source = 'template' (locations from EEGLAB's
% Standard-10-5-Cap385_witheog.elp through readlocs + convertlocs) or 'stored'
% (theta, radius, X, Y, Z, NaN where a channel has no position). The data are
% cut into consecutive epochs of epoch_pnts samples (the rest is dropped).
eeglab_dir = fullfile(ref_root, 'sccn+eeglab');
sasica_dir = fullfile(ref_root, 'dnacombo+SASICA');
addpath(genpath(fullfile(eeglab_dir, 'functions')));
addpath(fileparts(mfilename('fullpath')));  % our eeg_getica shadows EEGLAB's
in = load(input_mat);
labels = strsplit(in.labels, ',');
if strcmp(in.chanlocs_source, 'template')
  chanlocs = template_chanlocs(labels, eeglab_dir);
else
  for i = 1:numel(labels)
    chanlocs(i).labels = labels{i};
    if isnan(in.X(i))
      [chanlocs(i).theta, chanlocs(i).radius, chanlocs(i).X, chanlocs(i).Y, chanlocs(i).Z] = deal([]);
    else
      chanlocs(i).theta = in.theta(i); chanlocs(i).radius = in.radius(i);
      chanlocs(i).X = in.X(i); chanlocs(i).Y = in.Y(i); chanlocs(i).Z = in.Z(i);
    end
  end
end
EEG = struct();
data = reshape(double(in.data), size(in.data, 1), []);
n_epochs = floor(size(data, 2) / epoch_pnts);
EEG.data = reshape(data(:, 1:n_epochs * epoch_pnts), size(data, 1), epoch_pnts, n_epochs);
EEG.srate = double(in.srate);
EEG.nbchan = size(EEG.data, 1);
EEG.pnts = size(EEG.data, 2);
EEG.trials = size(EEG.data, 3);
EEG.icaweights = double(in.icaweights);
EEG.icasphere = double(in.icasphere);
EEG.icawinv = double(in.icawinv);
EEG.icachansind = 1:EEG.nbchan;
EEG.chanlocs = chanlocs;
here = pwd;
cd(fullfile(sasica_dir, 'private'));  % ADJUST is a private function of SASICA
[art, horiz, vert, blink, disc, soglia_DV, diff_var, soglia_K, med2_K, meanK, soglia_SED, med2_SED, SED, ...
 soglia_SAD, med2_SAD, SAD, soglia_GDSF, med2_GDSF, GDSF, soglia_V, med2_V, nuovaV] = ADJUST(EEG);
cd(here);
out = struct();
out.features = struct('TK', meanK, 'MEV', nuovaV, 'SAD', SAD, 'SVD', diff_var, 'SED', SED, 'GDSF', GDSF);
out.thresholds = struct('TK', soglia_K, 'MEV', soglia_V, 'SAD', soglia_SAD, 'SED', soglia_SED, 'GDSF', soglia_GDSF);
% component indices, 0-based for Python
out.labels = struct('artifacts', art(:)' - 1, 'horizontal', horiz(:)' - 1, 'vertical', vert(:)' - 1, ...
                    'blink', blink(:)' - 1, 'discontinuity', disc(:)' - 1);
out.chanlocs = struct('labels', {{chanlocs.labels}}, 'theta', {{chanlocs.theta}}, 'radius', {{chanlocs.radius}});
out.octave = version();
fid = fopen(output_json, 'w');
fprintf(fid, '%s\n', jsonencode(out, 'PrettyPrint', true));
fclose(fid);
end
