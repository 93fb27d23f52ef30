function chanlocs = template_chanlocs(labels, eeglab_dir, output_json)
% EEGLAB's chanlocs for the named channels, as EEGLAB computes them: readlocs of
% its Standard-10-5-Cap385_witheog.elp template, the channels picked by label,
% then convertlocs(..., 'sph2all'). With output_json, also writes labels, theta,
% radius, X, Y, Z there (the scalp-zone fixture).
template = readlocs(fullfile(eeglab_dir, 'functions', 'supportfiles', 'Standard-10-5-Cap385_witheog.elp'));
for i = 1:numel(labels)
  k = find(strcmpi({template.labels}, labels{i}));
  if numel(k) ~= 1, error('channel %s: %d matches in the template', labels{i}, numel(k)); end
  chanlocs(i) = template(k);
end
chanlocs = convertlocs(chanlocs, 'sph2all');
if nargin > 2
  out = struct('labels', {{chanlocs.labels}}, 'theta', [chanlocs.theta], 'radius', [chanlocs.radius], ...
               'X', [chanlocs.X], 'Y', [chanlocs.Y], 'Z', [chanlocs.Z], 'octave', version());
  fid = fopen(output_json, 'w');
  fprintf(fid, '%s\n', jsonencode(out, 'PrettyPrint', true));
  fclose(fid);
end
end
