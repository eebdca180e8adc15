"""The block layer: one factory per block of Figure 5, each returning a ``ct.nlsys``."""
