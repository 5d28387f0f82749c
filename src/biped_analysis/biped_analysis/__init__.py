"""Analysis of recorded walks: metrics, the paper's figures, animation, RViz markers."""
