"""What the cleaning chain did to one recording, in a few lines: the block ``neuroadapt clean`` ends with.

Everything comes from the QC record the chain wrote (``…_qc.json``, see
docs/contracts.md): the bad channels and why, ASR's share, each component
removed and the rule that removed it (with ADJUST's and ICLabel's labels), and
the time per stage.
"""

from __future__ import annotations

from typing import Any


def _percent(share: float | None) -> str:
    return "n/a" if share is None else f"{100 * share:.1f}%"


def _bad_channels(qc: dict[str, Any]) -> list[str]:
    bads = qc.get("bad_channels") or {}
    n_eeg = qc.get("input", {}).get("n_eeg_channels", qc.get("input", {}).get("n_channels"))
    of = f" of {n_eeg}" if n_eeg is not None else ""
    if not bads:
        return [f"bad channels: none{of}"]
    lines = [f"bad channels: {len(bads)}{of}"]
    lines += [f"  {channel:<6} {reason}" for channel, reason in bads.items()]
    interpolate = qc.get("stages", {}).get("interpolate", {})
    if interpolate.get("dropped"):
        lines.append("  dropped (no positions to interpolate from)")
    elif interpolate.get("channels"):
        lines.append(f"  interpolated after ICA: {', '.join(interpolate['channels'])}")
    return lines


def _asr(qc: dict[str, Any]) -> list[str]:
    asr = qc.get("asr") or {}
    if asr.get("skipped"):
        return [f"ASR: skipped ({asr['skipped']})"]
    cutoff = asr.get("cutoff")
    line = f"ASR (cutoff {cutoff:g} SD): " if isinstance(cutoff, (int, float)) else "ASR: "
    line += f"{_percent(asr.get('share_changed'))} of the samples changed"
    if asr.get("share_rejected") is not None:
        line += f", {_percent(asr['share_rejected'])} rejected"
    return [line]


def _components(qc: dict[str, Any]) -> list[str]:
    ica = qc.get("ica") or {}
    components = ica.get("components") or []
    removed = [component for component in components if component.get("rejected")]
    head = (f"ICA, {ica.get('method', 'unnamed method')}: {ica.get('n_components', len(components))} components, "
            f"{len(removed)} removed")
    if ica.get("variance_removed") is not None:
        head += f", {_percent(ica['variance_removed'])} of the variance"
    lines = [head]
    for component in removed:
        adjust = ", ".join(component.get("adjust_labels") or []) or "none"
        label = component.get("iclabel_label")
        probability = (component.get("iclabel") or {}).get(label)
        iclabel = f"{label} {probability:.2f}" if label and probability is not None else (label or "n/a")
        rule = component.get("rule") or "rejected"
        why = rule if rule.startswith("ADJUST") else f"{rule}; ADJUST: {adjust}"
        lines.append(f"  IC {component['index']:<3} {why}; ICLabel: {iclabel}")
    if qc.get("override"):
        override = qc["override"]
        lines.append(f"  override {override.get('file')}: reject {override.get('reject') or []}, "
                     f"keep {override.get('keep') or []}")
    return lines


def _timing(qc: dict[str, Any]) -> list[str]:
    stages = qc.get("stages") or {}
    seconds = {name: facts["seconds"] for name, facts in stages.items() if "seconds" in facts}
    if not seconds:
        return []
    parts = ", ".join(f"{name} {value:.1f}" for name, value in seconds.items())
    return [f"time per stage (s): {parts}; total {sum(seconds.values()):.1f}"]


def summarise_qc(qc: dict[str, Any], name: str | None = None) -> str:
    """The cleaning of one recording as a block of lines.

    Parameters
    ----------
    qc : dict
        A cleaning QC record (``…_qc.json``).
    name : str | None
        What to call the recording in the first line (default: the input's path).

    Returns
    -------
    str
        Lines: the input; bad channels, one per line with its reason; ASR's share of
        samples changed (and rejected); the components removed, each with its rule and
        ADJUST's and ICLabel's labels; the seconds per stage.
    """
    source = qc.get("input", {})
    head = f"cleaned {name or source.get('path', 'the recording')}"
    if source.get("sfreq") and source.get("n_samples") is not None:
        head += (f": {source.get('n_eeg_channels', source.get('n_channels'))} EEG channels, "
                 f"{source['n_samples'] / source['sfreq']:.1f} s at {source['sfreq']:g} Hz")
    return "\n".join([head, *_bad_channels(qc), *_asr(qc), *_components(qc), *_timing(qc)])
