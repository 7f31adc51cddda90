"""ics-lab: a research workbench for the Interactive Classifier System (robots that learn from teaching)."""

__version__ = "0.2.0"
