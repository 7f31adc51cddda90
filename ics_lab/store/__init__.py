"""The files a run writes and reads back: run and sweep folders, results tables, teaching
sessions, and the one reader of a user's path into populations and rule tables.

May import: the ground floor (errors, files, provenance), xcs, ics (the coverers a saved
population names), mining (the rule-table format) and the plug-in registry (the task of a
population that names none).
"""
