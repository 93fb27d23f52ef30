function [B, A] = yulewalk(N, f, m)
% Stand-in for MATLAB's yulewalk (Octave's signal package has none): returns the
% coefficients stored beside this file, computed in Python with
% meegkit.utils.asr.yulewalk (equal to MATLAB's to about 1e-14), after checking
% that the design asked for is the one they were computed for.
stored = load(fullfile(fileparts(mfilename('fullpath')), 'yulewalk_coefficients.mat'));
if N ~= stored.order || numel(f) ~= numel(stored.f) || max(abs(f(:) - stored.f(:))) > 1e-12 ...
        || numel(m) ~= numel(stored.m) || max(abs(m(:) - stored.m(:))) > 1e-12
    error('yulewalk:notStored', 'no stored coefficients for this design (order %d, f = %s)', N, mat2str(f));
end
B = stored.B(:)';
A = stored.A(:)';
end
