"""The paper's claims, one module per section (imported by :mod:`..runner`, never here).

Importing this package registers nothing; ``runner.load_claims()`` imports the modules listed in
``runner.CLAIM_MODULES`` explicitly.
"""
