"""Only what is the GECCO 2015 paper's: its models, its study, Tables 1-2, Figures 2-5."""
