"""Many runs: the grid, jobs and backends (local workers, Ray), progress, resume, and the
workflows over them (comparing teachers, the paper's experiment).

May import: runs, analysis, store, the plug-in registry and the ground floor.
"""
