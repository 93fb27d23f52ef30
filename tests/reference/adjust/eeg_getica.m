function icaact = eeg_getica(EEG)
% Stand-in for EEGLAB's eeg_getica on the ADJUST fixtures' path: the activations
% icaweights * icasphere * data(icachansind, :), as components x pnts x trials,
% without eeg_checkset (which needs the dipfit plugin). Written for neuroadapt.
icaact = EEG.icaweights * EEG.icasphere * reshape(EEG.data(EEG.icachansind, :, :), numel(EEG.icachansind), []);
icaact = reshape(icaact, size(icaact, 1), EEG.pnts, EEG.trials);
end
