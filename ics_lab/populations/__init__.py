"""Learned populations on a task: greedy evaluation, sampled states and agreement, differences
between populations, and the rule commands (tables, compaction, basic rules, recycling).

May import: runs, mining, store, xcs, the plug-in registry and the ground floor.
"""
