"""One run: its config, its components, the loop, the trials.csv format, the folder."""
