"""The Interactive Classifier System on top of the learner: rule generation from teaching (the
RGC), similarity covering, teaching triggers and budgets, and the session of one robot
(teaching and autonomous modes).

May import: xcs, the teacher contract and errors (no robotics, no files).
"""
