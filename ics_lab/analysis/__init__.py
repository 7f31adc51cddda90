"""Statistics, summaries and plots of results tables, and pictures of what robots did.

May import: store and the ground floor.
"""
