//! Input and output: case files, sweeps, time series, summaries, plots.
