"""Experiments: the paper's tables as a product feature. A grid of ordinary runs (scenarios x methods x
algorithms x seeds) with one budget (`lifecycle`), what they produced (`results`), and the statistics of the
table (`aggregate`: means with t-intervals, paired bootstrap differences against vanilla, verdicts)."""
