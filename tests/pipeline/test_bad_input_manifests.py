"""The bad-input catalogue, manifests: impossible settings, each with its key path and line, and what
``check-manifest --deep`` finds the files will make fail (``tests/helpers/bad_inputs.py`` says how a case is judged)."""

from __future__ import annotations

import pytest
from bad_inputs import BASE_MANIFEST, check_refused_in_one_line, edit_bytes, manifest_case, parameters_case, registry

from pipeline.cli import main

CASES, case = registry()


# --- manifests: impossible settings, each with its key path and line ----------------------------


@case
def manifest_h_freq_at_nyquist(tmp):
    return parameters_case(tmp, "bandpass: {h_freq: 125}", "parameters.bandpass.h_freq", "Nyquist", "125 Hz")


@case
def manifest_h_freq_above_nyquist_after_resampling(tmp):
    return parameters_case(tmp, "resample: {sfreq: 80}", "parameters.resample.sfreq", "Nyquist", "40 Hz")


@case
def manifest_h_freq_infinite(tmp):
    return parameters_case(tmp, "bandpass: {h_freq: .inf}", "parameters.bandpass.h_freq", "finite", "inf")


@case
def manifest_l_freq_not_below_h_freq(tmp):
    return parameters_case(tmp, "bandpass: {l_freq: 50}", "parameters.bandpass.l_freq", "must be below", "50 Hz")


@case
def manifest_l_freq_zero(tmp):
    return parameters_case(tmp, "bandpass: {l_freq: 0}", "parameters.bandpass.l_freq", "must be > 0")


@case
def manifest_nan(tmp):
    return parameters_case(tmp, "bandpass: {l_freq: .nan}", "parameters.bandpass.l_freq", "finite", "nan")


@case
def manifest_asr_cutoff_negative(tmp):
    return parameters_case(tmp, "asr: {cutoff: -5}", "parameters.asr.cutoff", "must be > 0", "-5")


@case
def manifest_alpha_two(tmp):
    return parameters_case(tmp, "stats: {alpha: 2}", "parameters.stats.alpha", "> 0 and < 1", "2")


@case
def manifest_n_fft_zero(tmp):
    return parameters_case(tmp, "psd: {n_fft: 0}", "parameters.psd.n_fft", "must be > 0")


@case
def manifest_n_fft_shorter_than_epochs(tmp):
    return parameters_case(tmp, "psd: {method: welch_padded, n_fft: 64}", "parameters.psd.n_fft", "101-sample epochs", "ignore")


@case
def manifest_resample_zero(tmp):
    return parameters_case(tmp, "resample: {sfreq: 0}", "parameters.resample.sfreq", "must be > 0")


@case
def manifest_resample_negative(tmp):
    return parameters_case(tmp, "resample: {sfreq: -250}", "parameters.resample.sfreq", "must be > 0", "-250")


@case
def manifest_tmax_before_tmin(tmp):
    return parameters_case(tmp, "epochs: {tmin: 0.5, tmax: 0.1}", "parameters.epochs.tmin", "end after they start")


@case
def manifest_n_segments_zero(tmp):
    return parameters_case(tmp, "epochs: {n_segments: 0}", "parameters.epochs.n_segments", "≥ 1")


@case
def manifest_unknown_channel(tmp):
    return parameters_case(tmp, "channel: FZ", "parameters.channel", "not a channel", "did you mean 'Fz'")


@case
def manifest_bogus_ica_method(tmp):
    return parameters_case(tmp, "ica: {method: fastica}", "parameters.ica.method", "one of 'picard'")


@case
def manifest_bogus_fit_data(tmp):
    return parameters_case(tmp, "ica: {fit_data: after}", "parameters.ica.fit_data", "did you mean 'after_asr'")


@case
def manifest_bogus_psd_method(tmp):
    return parameters_case(tmp, "psd: {method: spectopp}", "parameters.psd.method", "did you mean 'spectopo'")


@case
def manifest_bogus_psd_window(tmp):
    return parameters_case(tmp, "psd: {method: welch_padded, window: hamster}", "parameters.psd.window", "hamster", "get_window")


@case
def manifest_bogus_resample_method(tmp):
    return parameters_case(tmp, "resample: {method: cubic}", "parameters.resample.method", "'polyphase', 'fft'")


@case
def manifest_bogus_fir_design(tmp):
    return parameters_case(tmp, "bandpass: {fir_design: firwin3}", "parameters.bandpass.fir_design", "firwin2")


@case
def manifest_bogus_segment_span(tmp):
    return parameters_case(tmp, "epochs: {segment_span: session}", "parameters.epochs.segment_span", "'trials'")


@case
def manifest_bogus_talairach_variant(tmp):
    return parameters_case(tmp, "dipoles: {talairach_variant: mni}", "parameters.dipoles.talairach_variant", "'spm'")


@case
def manifest_band_reversed(tmp):
    return parameters_case(tmp, "bands: {theta: [8.0, 4.0]}", "parameters.bands.theta", "lower edge 8.0 Hz")


@case
def manifest_band_outside_pass_band(tmp):
    return parameters_case(tmp, "bands: {gamma: [30, 80]}", "parameters.bands.gamma", "outside the analysed 2–50 Hz")


@case
def manifest_star_levels_not_decreasing(tmp):
    return parameters_case(tmp, "figures: {star_levels: [0.05, 0.5, 0.0005]}", "parameters.figures.star_levels",
                           "decrease")


@case
def manifest_every_participant_excluded(tmp):
    base = BASE_MANIFEST.replace('  - id: "02"\n', '    exclude: noisy\n  - id: "02"\n') + "    exclude: moved\n"
    return manifest_case(tmp, "", [("participants", "participants:", ("every participant is excluded",))], base=base)


@case
def manifest_robot_log_on_a_rest_recording(tmp):
    base = BASE_MANIFEST.replace("eyesclosed: {eeg: test.bdf}", "eyesclosed: {eeg: test.bdf, robot: openloop.mcap}")
    return manifest_case(tmp, "", [("participants[0].recordings.eyesclosed.robot", "eyesclosed:",
                                    ("task condition", "eyesclosed rest recording"))], base=base)


@case
def manifest_mcap_given_as_eeg(tmp):
    base = BASE_MANIFEST.replace("eyesopen: {eeg: test.edf}", "eyesopen: {eeg: openloop.mcap}", 1)
    return manifest_case(tmp, "", [("participants[0].recordings.eyesopen.eeg", "eyesopen: {eeg: openloop.mcap}",
                                    ("robot log (MCAP), not an EEG recording",))], base=base)


@case
def manifest_system_file_given_as_eeg(tmp):
    base = BASE_MANIFEST.replace("eyesclosed: {eeg: test.bdf}", "eyesclosed: {eeg: /etc/passwd}")
    return manifest_case(tmp, "", [("participants[0].recordings.eyesclosed.eeg", "/etc/passwd",
                                    ("/etc/passwd", "not an EEG recording"))], base=base)


@case
def manifest_robot_log_not_mcap(tmp):
    base = BASE_MANIFEST.replace("robot: openloop.mcap", "robot: test.edf")
    return manifest_case(tmp, "", [("participants[0].recordings.openloop.robot", "robot: test.edf",
                                    ("an .mcap file (ours or a ROS 2 bag) or a .csv/.tsv/.csv.gz/.tsv.gz table, "
                                     "not test.edf",))], base=base)


@case
def manifest_derivatives_in_etc(tmp):
    base = BASE_MANIFEST.replace("  root: data\n", "  root: data\n  derivatives: /etc/neuroadapt-out\n")
    return manifest_case(tmp, "", [("dataset.derivatives", "derivatives:", ("system location",))], base=base)


@case
def manifest_derivatives_home(tmp):
    base = BASE_MANIFEST.replace("  root: data\n", "  root: data\n  derivatives: \"~\"\n")
    return manifest_case(tmp, "", [("dataset.derivatives", "derivatives:", ("system location",))], base=base)


@case
def manifest_derivatives_escaping_the_root(tmp):
    base = BASE_MANIFEST.replace("  root: data\n", "  root: data\n  derivatives: ../../outputs\n")
    return manifest_case(tmp, "", [("dataset.derivatives", "derivatives:",
                                    ("outside the dataset root", "--derivatives DIR"))], base=base)


@case
def manifest_derivatives_a_file(tmp):
    base = BASE_MANIFEST.replace("  root: data\n", "  root: data\n  derivatives: data/test.edf\n")
    return manifest_case(tmp, "", [("dataset.derivatives", "derivatives:", ("is a file, not a folder",))], base=base)


@case
def manifest_derivatives_on_the_command_line_in_etc(tmp):
    return manifest_case(tmp, "", [("--derivatives", "", ("system location", "/etc"))],
                         argv=("--derivatives", "/etc"))


@case
def manifest_several_problems_at_once(tmp):
    base = BASE_MANIFEST.replace("eyesclosed: {eeg: test.bdf}", "eyesclosed: {eeg: test.bdf, robot: openloop.mcap}")
    extra = """\
        parameters:
          bandpass: {h_freq: 200}
          asr: {cutoff: -5}
          stats: {alpha: 2}
          epochs: {tmin: 0.4, tmax: 0.0, n_segments: 0}
          channel: Fzz
        """
    return manifest_case(tmp, extra, [
        ("participants[0].recordings.eyesclosed.robot", "eyesclosed:", ("task condition",)),
        ("parameters.bandpass.h_freq", "bandpass:", ("Nyquist",)),
        ("parameters.asr.cutoff", "asr:", ("> 0",)),
        ("parameters.stats.alpha", "stats:", ("< 1",)),
        ("parameters.epochs.n_segments", "epochs:", ("≥ 1",)),
        ("parameters.epochs.tmin", "epochs:", ("end after they start",)),
        ("parameters.channel", "channel:", ("'Fzz'",)),
    ], base=base)


# --- `check-manifest --deep`: what the files will make fail ------------------------------------


#: Lines of BASE_MANIFEST: sub-01's eyes-open and open-loop recordings, sub-02's eyes-open one.
SUB01_EYESOPEN_LINE, SUB01_OPENLOOP_LINE, SUB02_EYESOPEN_LINE = 6, 8, 11
#: Every recording of BASE_MANIFEST has Fp1 (the real EDF has no Fz); the real BrainVision
#: recording, listed as a task recording, has no σ-threshold markers: the deep check always says so.
DEEP_EXTRA = "parameters:\n  channel: Fp1\n"
NO_SIGMA_MARKERS = ("participants[0].recordings.openloop.eeg", SUB01_OPENLOOP_LINE, ("no σ-threshold markers",))


@case
def deep_truncated_edf(tmp):
    built = manifest_case(tmp, DEEP_EXTRA, [
        ("participants[0].recordings.eyesopen.eeg", SUB01_EYESOPEN_LINE, ("test.edf", "truncated")),
        NO_SIGMA_MARKERS,
        ("participants[1].recordings.eyesopen.eeg", SUB02_EYESOPEN_LINE, ("test.edf", "truncated")),
    ], argv=("--deep",))
    edit_bytes(tmp / "data" / "test.edf", lambda b: b[:len(b) // 2])
    return built


@case
def deep_damaged_robot_log(tmp):
    built = manifest_case(tmp, DEEP_EXTRA, [
        NO_SIGMA_MARKERS,
        ("participants[0].recordings.openloop.robot", SUB01_OPENLOOP_LINE, ("openloop.mcap", "not a readable MCAP")),
    ], argv=("--deep",))
    edit_bytes(tmp / "data" / "openloop.mcap", lambda b: b[:len(b) // 2])
    return built


@case
def deep_brainvision_declaring_int16_over_float32(tmp):
    built = manifest_case(tmp, DEEP_EXTRA, [
        ("participants[0].recordings.openloop.eeg", SUB01_OPENLOOP_LINE, ("testbva.dat", "INT_16")),
    ], argv=("--deep",))
    edit_bytes(tmp / "data" / "testbva.vhdr", lambda b: b.replace(b"IEEE_FLOAT_32", b"INT_16"))
    return built


@case
def deep_channel_missing_from_a_recording(tmp):
    return manifest_case(tmp, "", [
        ("participants[0].recordings.eyesopen.eeg", SUB01_EYESOPEN_LINE, ("has no channel Fz",)),
        NO_SIGMA_MARKERS,
        ("participants[1].recordings.eyesopen.eeg", SUB02_EYESOPEN_LINE, ("has no channel Fz",)),
    ], argv=("--deep",))


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_refused_in_one_line(name, tmp_path, capsys):
    check_refused_in_one_line(CASES[name], tmp_path, capsys)


def test_catalogue_size():
    assert len(CASES) >= 15, len(CASES)


def test_the_undamaged_manifest_passes(tmp_path, capsys):
    built = manifest_case(tmp_path, "", [])
    assert main(built.argv) == 0
    assert "Participants:  2 (2 included, 0 excluded)" in capsys.readouterr().out
