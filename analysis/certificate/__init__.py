"""Stages from one :class:`~bearcert.model.formation.Formation` to typed, frozen results and a
verdict: ``check`` (structure, gains), ``pecert`` (PE, gamma, c), ``ratecert`` (Theorem 3,
cascade, exact local rate), ``validated`` (validated convergence certificate), ``simcert`` and
``crosscheck`` (simulation), ``certify`` (the verdict).  Formatting lives in
:mod:`bearcert.output`."""
