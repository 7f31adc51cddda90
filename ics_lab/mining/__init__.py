"""Working with learned populations: agreement and differences between them, rule tables,
compaction, basic rules across runs, and recycling rules into a new run.

May import: xcs, analysis (its statistical tests), files and errors (no task, no run:
``ics_lab.populations`` runs them on tasks).
"""
