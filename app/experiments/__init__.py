"""The paper's experiments (section 4) and parameter sweeps, as trials that run in workers."""
