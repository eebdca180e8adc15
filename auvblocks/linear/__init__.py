"""The linear-analysis layer: trim, linearisation, loop transfers, margins."""
