"""The manifest's ``parameters:`` block: every analysis choice, with the study's values.

Each stage reads its own section. A value the study gives (DESIGN §4) is its
default; a value the study leaves open is a named field whose docstring says
why it has the default it has. A manifest overrides any field by name, e.g.::

    parameters:
      bandpass: {l_freq: 1.0}
      bands: {theta: [4.0, 7.0]}

Stages own their sections: add a field to the section of the stage that uses
it, never a literal inside a function.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from typing import Any


@dataclass(frozen=True)
class ResampleParams:
    """Resampling, the first stage of the chain."""

    sfreq: float = 250.0
    """Target rate in Hz (the study's 250 Hz)."""
    min_sfreq: float = 100.0
    """Lowest input rate accepted, in Hz. Rates between this and ``sfreq`` are
    upsampled: that adds no information but keeps every later stage (window
    lengths, filters, the 1200-sample classifier epochs) at the study's rate.
    At 100 Hz the input's Nyquist frequency equals the band-pass's upper edge
    (50 Hz), so the whole analysed band is still present; below it part of the
    band would be missing, and the chain refuses the recording."""
    method: str = "polyphase"
    """``mne.io.Raw.resample`` method; polyphase filtering is faster and lighter
    than FFT resampling for the rational ratios of EEG rates (1000/250, 200/250)."""


@dataclass(frozen=True)
class BandpassParams:
    """Zero-phase FIR band-pass."""

    l_freq: float = 2.0
    """Lower pass-band edge in Hz (the study's 2 Hz)."""
    h_freq: float = 50.0
    """Upper pass-band edge in Hz (the study's 50 Hz)."""
    fir_design: str = "firwin"
    """Window-method FIR design with MNE's automatic transition bands and length
    (MNE's default; the study names no design)."""


@dataclass(frozen=True)
class BadChannelParams:
    """Automatic bad-channel detection (clean_rawdata criteria)."""

    flatline_s: float = 5.0
    """A channel constant for longer than this is flat (clean_rawdata's FlatlineCriterion)."""
    flat_jitter: float = 20 * 2.220446049250313e-16
    """Largest sample-to-sample change, in volts, that still counts as constant
    (clean_rawdata's MaxJitter of 20 machine epsilons)."""
    flat_amplitude_ratio: float = 0.05
    """A channel whose robust amplitude (scaled MAD after high-pass) is below this
    fraction of the median channel's is also flat: a disconnected electrode
    that only picks up amplifier noise. Not in clean_rawdata, which only sees
    exactly constant channels."""
    highpass_hz: float = 0.5
    """High-pass applied (to a copy) before the correlation and noise criteria;
    clean_rawdata's 0.25–0.75 Hz transition, centred."""
    correlation: float = 0.8
    """Minimum correlation with the robust prediction from the other channels (ChannelCriterion)."""
    correlation_window_s: float = 5.0
    """Window in which the correlation with the prediction is computed (clean_rawdata's 5 s)."""
    max_bad_time: float = 0.5
    """Share of windows a channel may fall below ``correlation`` before it is bad (MaxBadTime)."""
    ransac_samples: int = 50
    """Number of random channel subsets whose spherical-spline predictions are pooled (median)."""
    ransac_fraction: float = 0.25
    """Share of channels in each random subset (clean_rawdata's 25 %)."""
    ransac_seed: int = 435656
    """Seed of the random subsets, so the same input gives the same bad channels."""
    line_noise_z: float = 4.0
    """Robust z-score of high-frequency noise above which a channel is noisy (LineNoiseCriterion)."""
    noise_split_hz: float = 50.0
    """Frequency separating signal from high-frequency noise for the noise criterion
    (clean_rawdata's 50 Hz). Skipped when the recording holds nothing above it."""
    min_channels: int = 4
    """Fewer EEG channels than this cannot be judged against one another: the recording is refused."""
    max_bad_share: float = 0.5
    """When more than this share of the channels is bad (e.g. most electrodes flat or
    disconnected), the recording is unusable and refused."""


@dataclass(frozen=True)
class ASRParams:
    """Artifact Subspace Reconstruction (clean_rawdata semantics)."""

    cutoff: float = 20.0
    """Burst criterion k in standard deviations (the EEGLAB dialog's default, which most users run)."""
    calibration_max_z: float = 5.5
    """Largest channel RMS z-score a calibration window may have (clean_asr's reference
    tolerance; no lower bound, as in the notes: low-power windows are clean)."""
    calibration_max_bad_channels: float = 0.075
    """Largest share of channels outside ``calibration_z`` in a calibration window (7.5 %)."""
    calibration_window_s: float = 1.0
    """Length of the windows calibration data are chosen from (clean_asr's 1 s)."""
    min_calibration_s: float = 5.0
    """A recording shorter than this (s) is refused: too few windows to fit a distribution to."""
    min_clean_calibration_s: float = 15.0
    """When the clean windows hold fewer seconds than this, the whole recording calibrates
    instead (clean_asr's fallback; its robust estimators tolerate a minority of artifacts).
    asr_calibrate asks for "not much less than 30 s"; with a few seconds the fit of each
    component's RMS distribution rests on a few dozen windows and can come out so narrow
    that ordinary EEG crosses the threshold (seen with 6 s of a 20-s recording)."""
    threshold_window_s: float = 0.5
    """Window of the per-component RMS distribution that sets the thresholds (0.5 s)."""
    window_overlap: float = 0.66
    """Overlap of the calibration and threshold windows (clean_rawdata's 0.66)."""
    min_clean_fraction: float = 0.25
    """Smallest share of windows taken as clean in the RMS distribution fit (clean_rawdata)."""
    max_dropout_fraction: float = 0.1
    """Largest share of windows that may be dropouts in the RMS distribution fit (clean_rawdata)."""
    blocksize: int = 10
    """Samples per block of the robust calibration covariance: the geometric median is taken over
    the covariances of successive blocks this long (clean_rawdata's ``asr_calibrate`` default)."""
    line_freq_hz: float | None = 50.0
    """Mains frequency left out of ASR's statistics: notches at it and its harmonics below
    Nyquist join the spectral weighting (see ``pipeline.preprocess.asr`` for why); the output
    keeps the band. None: clean_rawdata's Yule-Walker weighting alone."""
    line_notch_width_hz: float = 2.0
    """Width (−3 dB) of each mains notch in the spectral weighting, Hz."""
    processing_window_s: float = 0.5
    """Shortest processing window; the window is max(this, 1.5·channels/sfreq) (clean_rawdata)."""
    max_dims: float = 0.66
    """Largest share of dimensions that may be reconstructed in one window (clean_rawdata's maxdims)."""


@dataclass(frozen=True)
class ICAParams:
    """Extended-infomax ICA (picard)."""

    method: str = "picard"
    """Picard with ``ortho=False, extended=True`` reaches extended infomax's solution (EEGLAB runica)."""
    random_state: int = 97
    """Seed of the unmixing initialisation, so the same input gives the same components."""
    max_iter: int = 500
    """Iteration limit of picard."""
    fit_data: str = "before_asr"
    """What the unmixing is learned from: ``"before_asr"``, the band-passed
    recording without its bad channels (average reference), or ``"after_asr"``,
    the ASR output. The components are removed from the ASR output either way,
    so the signal goes through ASR, then ICA, as in the study. ICA assumes a
    fixed mixing, which ASR's window-by-window reconstruction breaks; and at
    the study's cutoff ASR already removes most of each blink (see the QC
    record's ``validation`` on simulated data), so an ICA learned after it has
    no ocular component to find and ADJUST's EM thresholds then split the
    brain components instead."""
    rank_tol: float = 1e-6
    """Singular values below this fraction of the largest count as zero when the data's rank is read."""
    min_samples_per_weight: float = 20.0
    """At least this many samples per unmixing weight (n_samples ≥ k·n²): caps the
    number of components of a short recording."""
    fit_samples_per_weight: float = 60.0
    """A long recording is fitted on every d-th sample, keeping about this many
    samples per weight (well over the 20·n² rule of thumb)."""


@dataclass(frozen=True)
class ADJUSTParams:
    """ADJUST component rejection."""

    epoch_s: float = 5.0
    """Length of the epochs the features are computed on (the plugin's 5 s)."""
    mev_trim_fraction: float = 0.01
    """With more than ``mev_trim_min_epochs`` epochs, this top share of epoch variances is dropped for MEV."""
    mev_trim_min_epochs: int = 100
    """Epoch count above which MEV trims its largest variances (ADJUST)."""
    gdsf_neighbours: int = 10
    """Nearest channels whose weighted mean a channel's map value is compared with (ADJUST's 10)."""
    gdsf_length_scale: float = 1.0
    """Distance scale of the GDSF weights exp(−d/scale), in head radii: positions are
    projected on the unit sphere fitted to the electrodes. The weights are
    normalised to sum to one, so a smooth map scores near zero and a map
    concentrated on one electrode near one. (ADJUST's code takes d in
    millimetres, where the weights vanish and GDSF becomes max |a_i|.)"""
    em_max_iter: int = 500
    """Iteration limit of the two-Gaussian EM fit of each feature."""
    em_tol: float = 1e-10
    """Change in log-likelihood per value below which the EM fit has converged."""


@dataclass(frozen=True)
class EpochParams:
    """Epochs after the σ-threshold markers."""

    tmin: float = 0.0
    tmax: float = 0.4
    """Epochs run from the marker to +400 ms (the study)."""
    n_segments: int = 3
    """The session is split into thirds T1, T2, T3 (the study)."""
    segment_span: str = "trials"
    """What is split into thirds: ``"trials"``, the span from the first ``trial_start``
    to the last ``trial_end`` marker (the task itself, without the set-up minutes
    before and after it), or ``"recording"``, the whole recording. The study says
    only "the first 1/3, second 1/3 and third 1/3"."""
    alignment_tolerance_s: float = 0.05
    """How far (s) an EEG/robot pair of equal markers may lie from the common offset
    to count as the same event. LSL marker latencies are a few ms; markers of one
    trial are hundreds of ms apart, so 50 ms keeps the two apart."""


@dataclass(frozen=True)
class PSDParams:
    """Power spectra of the 400-ms epochs.

    A 100-sample epoch at 250 Hz has a Rayleigh resolution of 1/0.4 s = 2.5 Hz.
    The default is what EEGLAB's ``spectopo`` does on epochs this short (the
    study's tool): Welch's method with one Hamming window spanning the whole
    epoch, zero-padded. Zero-padding to 250 points puts the bins on a 1-Hz grid
    (so the band edges fall on bins) without improving the 2.5-Hz resolution.
    ``method="multitaper"`` (DPSS tapers, half-bandwidth ``mt_bandwidth / 2``)
    trades resolution for lower variance.
    """

    method: str = "welch"
    """``"welch"`` (one zero-padded window per epoch) or ``"multitaper"``."""
    window: str = "hamming"
    """Welch window (``spectopo`` uses Hamming)."""
    n_fft: int = 250
    """FFT length in samples; 250 at 250 Hz gives 1-Hz bins."""
    mt_bandwidth: float = 5.0
    """Full bandwidth of the multitaper method in Hz (time-half-bandwidth 1, one taper
    at 0.4 s, would be 2.5 Hz; 5 Hz gives three tapers)."""
    fmin: float = 1.0
    fmax: float = 50.0
    """Frequency range kept in the spectra, in Hz (the pass-band is 2–50 Hz)."""
    epochs_per_chunk: int = 500
    """Epochs passed to the array PSD at once: bounds memory at paper size."""


@dataclass(frozen=True)
class StatsParams:
    """Group statistics."""

    alpha: float = 0.05
    """Significance level of the sentences ("there was a significant difference")."""


@dataclass(frozen=True)
class DipoleParams:
    """Single equivalent dipoles of the kept ICA components (the study's DIPFIT step)."""

    talairach_variant: str = "other"
    """Which of Lancaster et al.'s (2007) MNI-to-Talairach matrices to use: ``"spm"``,
    ``"fsl"`` or ``"other"``. Positions come from MNE's fsaverage (MNI-305 space), which
    was normalised with neither SPM nor FSL, so the transform for other templates."""
    acc_abs_x_mm: float = 15.0
    """Anterior-cingulate region, Talairach mm: ``|x|`` at most this (the cingulate gyri of
    both hemispheres, Brodmann areas 24 and 32, lie within about 15 mm of the midline)."""
    acc_y_mm: tuple[float, float] = (-10.0, 45.0)
    """Anterior-cingulate region, Talairach y range in mm (from the anterior end of BA 24
    behind the anterior commissure to the genu of the corpus callosum)."""
    acc_z_mm: tuple[float, float] = (-5.0, 45.0)
    """Anterior-cingulate region, Talairach z range in mm (pregenual to dorsal BA 32)."""
    max_rv: float = 0.15
    """Dipoles with a larger residual variance are not drawn in figure 7 (EEGLAB's usual 15 %)."""


@dataclass(frozen=True)
class FigureParams:
    """The study's figures."""

    star_levels: tuple[float, float, float] = (0.05, 0.005, 0.0005)
    """p below these draws one, two, three stars (the study's figure 5 and 6 captions)."""
    action_bounds: tuple[float, float] = (0.35, 0.45)
    """Bounds of σ̄1 drawn in figure 8 (the study's range approaching the singularity)."""
    dpi: int = 150
    """Resolution of the PNG files."""


def _default_bands() -> dict[str, tuple[float, float]]:
    return {"delta": (2.0, 4.0), "theta": (4.0, 8.0), "alpha": (8.0, 13.0), "beta": (13.0, 30.0)}


@dataclass(frozen=True)
class ScreenParams:
    """Screening: is a recording worth cleaning at all (the study excluded two for corrupted data)?"""

    window_s: float = 1.0
    """Length of the windows a recording is judged in, s."""
    max_rms_uv: float = 100.0
    """A window whose median channel RMS (after removing each channel's linear trend) exceeds this
    holds no usable EEG (a floating input, an amplifier fault), µV. Scalp EEG is tens of µV;
    a blink raises only the frontal channels, not the median."""
    min_rms_uv: float = 0.1
    """A window whose median channel RMS is below this is flat (amplifier off or saturated), µV."""
    max_bad_share: float = 0.5
    """A recording with more than this share of unusable windows is excluded from EEG analysis."""


@dataclass(frozen=True)
class Parameters:
    """All parameters, by stage. ``Parameters()`` holds the study's values."""

    resample: ResampleParams = field(default_factory=ResampleParams)
    bandpass: BandpassParams = field(default_factory=BandpassParams)
    bad_channels: BadChannelParams = field(default_factory=BadChannelParams)
    asr: ASRParams = field(default_factory=ASRParams)
    ica: ICAParams = field(default_factory=ICAParams)
    adjust: ADJUSTParams = field(default_factory=ADJUSTParams)
    epochs: EpochParams = field(default_factory=EpochParams)
    psd: PSDParams = field(default_factory=PSDParams)
    stats: StatsParams = field(default_factory=StatsParams)
    bands: dict[str, tuple[float, float]] = field(default_factory=_default_bands)
    """Band edges in Hz. The study names the bands but prints no edges."""
    channel: str = "Fz"
    """The channel of the study's per-channel ANOVA."""
    dipoles: DipoleParams = field(default_factory=DipoleParams)
    figures: FigureParams = field(default_factory=FigureParams)
    screen: ScreenParams = field(default_factory=ScreenParams)

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-ready copy (for the records stages write)."""
        return asdict(self)

    def for_stage(self, *sections: str) -> ParameterSlice:
        """The sections one stage reads, and only those (the workflow's per-rule ``params:``).

        Parameters
        ----------
        *sections : str
            Top-level names (:func:`section_names`), e.g. ``"bandpass"``, ``"bands"``.

        Returns
        -------
        ParameterSlice
            Reads like this object for the named sections; reading any other raises
            :class:`UndeclaredParameterError`. Its repr spells every value, so Snakemake,
            which compares a job's params by repr, reruns the job exactly when one changes.

        Raises
        ------
        ValueError
            When a name is not a section.
        """
        unknown = [name for name in sections if name not in section_names()]
        if unknown:
            raise ValueError(f"not parameter sections: {', '.join(unknown)}")
        return ParameterSlice({name: getattr(self, name) for name in section_names() if name in sections})


class UndeclaredParameterError(LookupError):
    """A stage read a parameter section its rule did not declare (it would not rerun when that changes).

    Not an ``AttributeError``, so ``getattr(params, name, default)`` cannot turn it into a default."""


class ParameterSlice(dict):
    """Some sections of :class:`Parameters` (see :meth:`Parameters.for_stage`); immutable.

    Read like :class:`Parameters` (``params.bandpass.l_freq``). A ``dict`` (of
    section name to value) only because Snakemake records a job's params, to
    rerun it when they change, only when they are of a built-in type; it records
    their ``repr``, which here spells every value.

    Parameters
    ----------
    sections : mapping
        ``{section name: value}``, in :class:`Parameters` field order.
    """

    __slots__ = ()

    def __getattr__(self, name: str) -> Any:
        if name in self:
            return self[name]
        if name in section_names():
            raise UndeclaredParameterError(
                f"parameters.{name} is not among this stage's declared sections ({', '.join(self) or 'none'}): "
                "add it to the rule's params so that editing it reruns the stage")
        raise AttributeError(name)

    def _immutable(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError("parameter slices are immutable")

    __setattr__ = __setitem__ = __delitem__ = __ior__ = _immutable
    update = pop = popitem = clear = setdefault = _immutable

    def __reduce__(self):
        return (ParameterSlice, (dict(self),))

    def __repr__(self) -> str:
        return f"ParameterSlice({', '.join(f'{name}={value!r}' for name, value in self.items())})"

    @property
    def sections(self) -> tuple[str, ...]:
        """The declared section names."""
        return tuple(self)

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-ready copy of the declared sections (for the records stages write)."""
        return {name: asdict(value) if is_dataclass(value) else
                {key: list(edges) for key, edges in value.items()} if isinstance(value, dict) else value
                for name, value in self.items()}


def section_names() -> list[str]:
    """The top-level keys a ``parameters:`` block may hold."""
    return [f.name for f in fields(Parameters)]


def field_names(section: str) -> list[str]:
    """The keys a section may hold (empty for a section that is a plain value or mapping)."""
    value = getattr(Parameters(), section)
    return [f.name for f in fields(value)] if is_dataclass(value) else []


def parameters_from_mapping(mapping: dict[str, Any] | None) -> Parameters:
    """Build :class:`Parameters` from a manifest block, assumed already validated.

    Parameters
    ----------
    mapping : dict | None
        The ``parameters:`` block; missing sections and keys keep their defaults.
    """
    params = Parameters()
    for section, value in (mapping or {}).items():
        current = getattr(params, section)
        if is_dataclass(current):
            value = replace(current, **value)
        elif isinstance(current, dict):
            value = {**current, **{name: tuple(edges) for name, edges in value.items()}}
        params = replace(params, **{section: value})
    return params
