"""`auvpolar tune`: a law's gains searched against a campaign objective (Optuna TPE, the campaigns on
Dask as the inner loop), trained on one seed's draws and reported on another's.

space.py (the gains' ranges and the law's conditions), objective.py (a point's campaign and its
score), command.py (the command line's checks, the study, Ctrl-C), report.py (TUNE.md, trials.csv,
tuned.toml).
"""
