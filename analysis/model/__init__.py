"""The paper's objects: geometry, sensing graph, gains, rigidity, desired motion, PE levels, SDPs,
bounds (Lemmas A1, A2), rates (Theorem 3, Proposition), the simulator and the validated route's
numerics.  No text, no JSON: stages in :mod:`bearcert.certificate` turn these into results."""
