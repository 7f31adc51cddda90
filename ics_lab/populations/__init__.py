"""Learned populations on a task: greedy evaluation, sampled states and agreement, differences
between populations, the rule commands (tables, compaction, basic rules, recycling), and
pictures of a policy's episode.

May import: runs, mining, store, xcs, analysis (the drawing of pictures), the plug-in registry
and the ground floor.
"""
