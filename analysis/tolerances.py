"""Every numerical tolerance bearcert uses, in one place, each with why it has its value.

A tolerance here never turns a float into a proof: it is the width of the guard band between
"holds" and "undecided", or the slack allowed for an integrator's own error.
"""

from __future__ import annotations

# Eigenvalues of the 3x3 window averages A(t) (entries bounded by m): float eigvalsh is backward
# stable, so its error is a few ulp times ||A|| <= m; 1e-10 m leaves six orders of headroom.
PE_EIGEN_GUARD = 1e-10

# An SDP optimum is accepted only if the min eigenvalue of A_k - mu I, recomputed by eigvalsh,
# agrees with the solver's mu to this absolute tolerance (Clarabel's default gap is ~1e-8).
SDP_RECHECK_TOL = 1e-6

# The SDP (over its window starts) and the eigenvalue re-check over the SAME windows must agree to
# this relative tolerance before the PE level counts as cross-checked.
SDP_AGREEMENT_RTOL = 1e-5

# Simulator tolerances (solve_ivp): rtol 1e-8 with a per-component absolute tolerance of 1e-10,
# so that no agent's error hides under the RMS norm of the others.
SIM_RTOL = 1e-8
SIM_ATOL = 1e-10
# certify keeps the closed loop's (K, n, 3) states (for the 3-D trajectory figure) only up to this
# many agents: beyond it the figure is unreadable and the states are the run's main memory cost
# (3,001 samples x 20,000 agents x 9 floats = 4.3 GB); edge and estimator errors are always kept
SIM_STORE_STATES_MAX_AGENTS = 1000
# the simulator applies its edge operators as dense arrays up to this many edges (a scipy sparse
# product costs ~15 us of dispatch, a dense one on a tiny formation ~4 us; at 100 edges they are
# even), as scipy sparse matrices above
DENSE_EDGE_LIMIT = 64
# the PE quadrature of a non-rotating motion samples (span/h + window/h) points, h = T/2000: at
# most this many (about 150 MB of 3x3 matrices); a shorter window is INCONCLUSIVE, never a hang
PE_QUADRATURE_MAX_SAMPLES = 2_000_000
# the exact local rate's Floquet monodromy (one period of a 6x6 matrix ODE) is budgeted by its
# right-hand-side evaluations (MAX_RHS_EVALUATIONS, deterministic); this wall clock is only the
# safety net (issue #23), about 3x what the evaluations take here: past either the rate is
# INCONCLUSIVE (SimulationBudgetError, named), never a hang (red team, issue #16)
LOCAL_RATE_SECONDS = 90.0

# Cross-check of a certified envelope against a simulation: the simulated error may exceed the
# envelope only by the integrator's own error, bounded by this relative slack plus an absolute
# floor of SIM_ERROR_FLOOR times the initial error (the global error of an rtol 1e-8 run over a
# few hundred seconds stays well below 1e-6 relative).
ENVELOPE_RTOL = 1e-6
SIM_ERROR_FLOOR = 1e-7

# Desired positions of two neighbours closer than this fraction of the formation's own length
# scale (the largest desired edge length) count as coinciding (the bearing is undefined).
COINCIDENCE_RTOL = 1e-9

# A declared period of an expression motion is checked on samples to this relative tolerance.
PERIOD_SAMPLE_RTOL = 1e-8

# Ties between cascade rates (Proposition): rates within this relative distance are a tie, and
# the tie is broken by a factor 0.99 (prop.cascade_tight; registered in proofs_check).
RATE_TIE_RTOL = 1e-9
RATE_TIE_FACTOR = 0.99

# The simulator stops after this many right-hand-side evaluations (a stiff or pathological
# formation); the cross-check is then reported as not run.
MAX_RHS_EVALUATIONS = 200_000

# A float computed from exact rationals in a handful of correctly rounded operations (a sum, a
# sqrt, a quotient) is within a few ulp (~1e-15 relative) of the exact value; bounds.py moves such
# a float by this relative amount in the safe direction (a lower bound down, an upper bound up) so
# that the float it reports is on the right side of the exact quantity.
FLOAT_ROUNDING_GUARD = 1e-13

# Work budget of the validated route (issue #22, deterministic): enclosure pieces evaluated
# (accepted or rejected), summed over the lambda fractions tried.  Past it the route reports that
# it could not reach the region and the other routes stand; the same spec gets the same verdict
# on any machine and at any load.  Set so that paper-pyramid and the bundled examples keep
# their verdicts with room to spare (see the measured counts in tests/test_validated_soundness.py).
VALIDATED_MAX_PIECES = 20000
# Wall-clock safety net of the validated route, seconds: never reached on a spec the work budget
# admits (paper-pyramid: ~10 s, lff-5 ~60 s on a quiet machine, 387 s at load 11 on 2 cores);
# its expiry is a named CannotProveError (budget_reached=True).
VALIDATED_WALL_SAFETY = 1800.0

# Cross-check slack for the simulation's own global error: per component the integrator keeps its
# local error below SIM_RTOL |y| + SIM_ATOL; the global error of an edge error (6 components) is
# taken as sqrt(6) * SIM_GLOBAL_ERROR_FACTOR * (SIM_RTOL * state scale + SIM_ATOL), the state scale
# being the largest |p_i|, |v_i| component along the run.  Measured against an rtol 1e-12 run: at
# most 0.11 x (SIM_RTOL scale + SIM_ATOL) on the bundled examples and 8e-4 x on a 300-agent grid
# (30 s); 10 leaves two orders of headroom for longer runs.  Evidence, like the cross-check itself.
SIM_GLOBAL_ERROR_FACTOR = 10.0

# ----------------------------------------------------------------------------- expression motions
# (analysis/model/exprproof.py, issue #16: rigorous Assumption 1 / Definition 1 steps)
# Candidates for the exact period behind a float declared period: rational multiples p/q pi and
# rationals p/q with q <= this (periods people write: 2 pi, pi/2, 4 pi/3, 0.5, ...), accepted when
# within EXPR_PERIOD_CANDIDATE_RTOL relative of the float (a float carries ~1e-16 relative error;
# 1e-12 leaves room for a period typed with 13 digits and excludes unrelated rationals).
EXPR_PERIOD_MAX_DENOMINATOR = 64
EXPR_PERIOD_CANDIDATE_RTOL = 1e-12
# The refutation of a period searches t over this many periods (a lie that shows only after some
# tens of seconds is caught; 64 periods of 2 pi is 400 s), this many float samples per period (the
# largest mismatches are then proven by ball arithmetic).
EXPR_PERIOD_SEARCH_PERIODS = 64
EXPR_PERIOD_SEARCH_POINTS = 256
# A refuted period whose proven mismatch is below this, relative to 1 + |f|, is float noise (a
# float period 6.283185307179586 for 2 pi gives ~1e-16): "write the exact period", not invalid input.
EXPR_PERIOD_NOISE_RTOL = 1e-9
# Wall-clock limit of one symbolic call (simplify, limit): sympy may take minutes on a hostile
# expression; past this the step is "not proven" (never a hang).
EXPR_SYMBOLIC_SECONDS = 3.0
# ... that limit is a safety net (issue #23: its expiry is a named "budget reached" reason); the
# deterministic bound is the size of the expression handed to sympy: above this many operations
# (sympy.count_ops) a symbolic attempt is not made ("not proven"), on any machine.
EXPR_SYMBOLIC_MAX_OPS = 400
# Cover of one period for sup ||v*||, sup ||u*||, min ||p_ij*||: start with this many cells, bisect
# a cell until its enclosure is within EXPR_BOUND_RTOL of the attained sampled extreme (a 1 %
# overestimate of a sup bound is harmless; tighter costs cells), at most this many cells in all
# (each cell costs one ball evaluation of every agent, ~1 ms for three agents: <= 10 s).
EXPR_COVER_INITIAL_CELLS = 64
EXPR_COVER_MAX_CELLS = 8_192
EXPR_BOUND_RTOL = 1e-2
# A cell narrower than this (seconds) whose enclosure is still infinite is a pole candidate
# (decided by sympy.limit), not refined further.
EXPR_POLE_WIDTH = 1e-9
# Rigorous PE level: uniform grids of one period, doubled from the first to the last count until
# the lower bound is positive (the error is ~ L h / 4 + 2 m h / T with L the proven derivative
# bound, h = P / cells); 32768 cells cost ~10 s of ball arithmetic per follower.
EXPR_PE_INITIAL_CELLS = 256
EXPR_PE_MAX_CELLS = 32_768
# Wall-clock budget of all expression-motion proofs of one certify run (period, bounds, PE of every
# follower), seconds; past it each unfinished step is undecided and the verdict at most SUPPORTED.
EXPR_PROOF_BUDGET = 30.0  # (legacy name; now the wall-clock safety net, see below)
# Issue #23: the budgets that decide are counted in work units (one unit: a ball evaluation of a
# cover cell, a lambda_min check of a window start, one symbolic call), so a loaded machine gives
# the same results as a quiet one.  All proofs of one motion share EXPR_PROOF_UNITS; the bounds'
# cover may use EXPR_BOUNDS_UNITS of it, one follower's PE level EXPR_PE_UNITS.  The wall-clock
# values (EXPR_PROOF_BUDGET, EXPR_PE_SECONDS, EXPR_BOUNDS_SECONDS) are safety nets only, set at
# about 3x the time the units take on a quiet machine: their expiry is a named "budget reached".
EXPR_PROOF_UNITS = 40_000
EXPR_PERIOD_UNITS = 4_000  # the period proof's own budget (before the shared one starts)
EXPR_BOUNDS_UNITS = 10_000  # the cover's cell cap (8,192) plus the pole / zero searches
EXPR_PE_UNITS = 16_000  # ~10 s of ball arithmetic per follower here (orbit-expr: 2,000-6,000)
EXPR_PROOF_SAFETY_SECONDS = 3 * EXPR_PROOF_BUDGET
# ... and the grid is refined while the proven level is below (1 - EXPR_PE_RTOL) times the float
# estimate of the same windows (the level enters the Theorem 3 rates: 5 % is the price of rigour).
EXPR_PE_RTOL = 0.05
# ... of which one follower's rigorous PE level may take at most this long (the others keep theirs),
# and the cover for the bounds at most EXPR_BOUNDS_SECONDS.
EXPR_PE_SECONDS = 10.0
EXPR_BOUNDS_SECONDS = 10.0
