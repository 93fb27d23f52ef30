function em_reference(input_mat, output_json, ref_root)
% Run the EM threshold of SASICA's ADJUST.m on constructed vectors; write thresholds (or errors) to JSON.
%
% Called by python tests/reference/adjust/make_fixtures.py (see there). EM is a
% subfunction of SASICA's private/ADJUST.m and cannot be called from outside,
% so it is copied, with its Bayes helper and SASICA's rep2struct, into a
% temporary folder for the run (nothing of it is kept). The input .mat holds
% a cell array `vectors`; the output has, for each, the threshold (null for
% NaN) or the error message the reference stopped with.
sasica_private = fullfile(ref_root, 'dnacombo+SASICA', 'private');
source = fileread(fullfile(sasica_private, 'ADJUST.m'));
first = strfind(source, 'function [last,med1,med2,var1,var2,prior1,prior2]=EM(vec)');
last = strfind(source, '% trim_and_max()');
folder = tempname();
mkdir(folder);
fid = fopen(fullfile(folder, 'EM.m'), 'w');
fprintf(fid, '%s', source(first:last - 1));
fclose(fid);
copyfile(fullfile(sasica_private, 'rep2struct.m'), folder);
addpath(folder);
in = load(input_mat);
results = cell(1, numel(in.vectors));
for i = 1:numel(in.vectors)
  try
    results{i} = struct('threshold', EM(double(in.vectors{i}(:)')), 'error', '');
  catch err
    results{i} = struct('threshold', NaN, 'error', err.message);
  end
end
rmpath(folder);
confirm_recursive_rmdir(false, 'local');
rmdir(folder, 's');
fid = fopen(output_json, 'w');
fprintf(fid, '%s\n', jsonencode(struct('results', {results}, 'octave', version()), 'PrettyPrint', true));
fclose(fid);
end
