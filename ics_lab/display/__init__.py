"""The display component: what a run did, step by step, for the rerun viewer.

The session and the run loop hand the recorder one ``StepRecord`` per step and a
few problem-level figures; the default ``Recorder`` does nothing with them, so a run
that does not record pays nothing. ``RerunRecorder`` (``ics_lab.display.rerun``)
writes them to an ``.rrd`` file. The recorder only observes: it never changes what
the learner, the task or the teacher do.

May import: the learner's public API (xcs), the task contract and errors; rerun, lazily.
"""

from ics_lab.display.records import RULE_COLUMNS, Recorder, StepRecord

__all__ = ["Recorder", "StepRecord", "RULE_COLUMNS"]
