"""The validated convergence certificate's numerics (issue #12): vectorised interval arithmetic
(``interval``), the rotating-frame formation error system (``system``), the validated enclosure
(``enclosure``), the exact local certificate and caps (``lyapunov``), the cascade region and
envelopes (``region``), and the orchestration from a model (``route``)."""
