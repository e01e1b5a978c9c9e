"""bearcert: machine-checked stability certificates for bearing-based leader-follower formations.

The numerical side (``analysis``) goes from a formation spec to a certificate; the symbolic
side lives in ``proofs_check``.  See README.md for the notation table that maps the paper's
symbols to the names used here.
"""

__version__ = "0.1.0"
