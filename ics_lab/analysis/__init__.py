"""Statistics, summaries and plots of results tables.

May import: store and the ground floor.
"""
