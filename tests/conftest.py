"""Shared hypothesis settings for the auvblocks tests.

The suite must stay fast (well under a minute on 2 cores), so property tests use
a modest number of examples and no deadline (a deadline is a timed assertion,
and the first call of a numpy function can be slow on a loaded machine).
"""

from hypothesis import settings

settings.register_profile("auvblocks", max_examples=60, deadline=None)
settings.load_profile("auvblocks")
