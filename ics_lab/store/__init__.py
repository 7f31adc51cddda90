"""The files a run writes and reads back: run and sweep folders, results tables, teaching sessions.

May import: the ground floor (errors, files, provenance), xcs.
"""
