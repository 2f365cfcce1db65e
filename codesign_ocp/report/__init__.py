"""What the command line writes and shows: run folders, sparsity reports, plots, live progress."""
