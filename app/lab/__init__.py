"""The RECNA lab: a headless core (state, one simulation thread, jobs, the lab folder) and,
in :mod:`app.lab.dashboard` only, the viser dashboard that shows and drives it."""
