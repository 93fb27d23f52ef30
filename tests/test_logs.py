"""A workflow job's log file: what it catches, what the report reads back from it."""

from __future__ import annotations

import logging
import warnings

import mne

from pipeline.logs import job_log, logged_warnings


def test_job_log_takes_the_stages_messages_mne_warnings_and_python_warnings(tmp_path):
    log = tmp_path / "logs" / "clean" / "sub-01_acq-openloop.log"
    mne_logger = logging.getLogger("mne")
    before = mne_logger.handlers[:], mne_logger.propagate, logging.getLogger().level
    with job_log(log):
        logging.getLogger("pipeline.preprocess.chain").info("ICA: 31 components")
        logging.getLogger("pipeline.preprocess.chain").debug("not written")
        mne.utils.logger.info("MNE's progress: below WARNING, not written")
        mne.utils.logger.warning("an MNE message")
        mne.utils.warn("an MNE warning")  # a Python warning
        warnings.warn("a Python warning", RuntimeWarning, stacklevel=1)
    assert (mne_logger.handlers, mne_logger.propagate, logging.getLogger().level) == before
    text = log.read_text()
    assert "INFO pipeline.preprocess.chain: ICA: 31 components" in text
    assert "not written" not in text
    found = logged_warnings([log, tmp_path / "missing.log"])
    assert any(w.logger == "mne" and w.message == "an MNE message" for w in found)
    assert any(w.logger == "py.warnings" and "a Python warning" in w.message for w in found)
    assert any(w.logger in ("mne", "py.warnings") and "an MNE warning" in w.message for w in found)
    assert {w.level for w in found} == {"WARNING"}
    assert all(w.log == log for w in found)


def test_job_log_is_started_anew_and_ends_with_the_job(tmp_path):
    log = tmp_path / "job.log"
    log.write_text("2020-01-01 00:00:00,000 WARNING old: from an earlier run\n")
    with job_log(log):
        logging.getLogger("stats.group").warning("one participant left out")
    logging.getLogger("stats.group").warning("after the job")
    assert [w.message for w in logged_warnings([log])] == ["one participant left out"]
