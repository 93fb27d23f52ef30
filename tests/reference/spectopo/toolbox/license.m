function result = license(command, feature)
% LICENSE  Report MATLAB's Signal Processing Toolbox as present (neuroadapt's parity fixtures).
%
% spectopo() takes its pwelch branch only when license('checkout', 'Signal_Toolbox') is
% true, as in MATLAB with the toolbox (the study's set-up). GNU Octave's license() is
% false for that feature, so spectopo would fall back to EEGLAB's spec(). With this
% folder first on the path, Octave's signal package pwelch() runs instead.
if nargin == 2 && strcmpi(command, 'checkout') && strcmpi(feature, 'Signal_Toolbox')
    result = true;
else
    error('neuroadapt:license', 'this stand-in answers only license(''checkout'', ''Signal_Toolbox'')');
end
