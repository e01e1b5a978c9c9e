# %% [markdown]
# # bearcert in a notebook
#
# A percent-format notebook (open it in Jupyter with jupytext, or in VS Code / Spyder as cells;
# `python examples/notebook.py` runs it top to bottom).  `tests/test_newcomer_api.py` executes it.
#
# It certifies the paper's Section 5 example, shows the certificate, turns its per-follower rows
# into a table, plots the simulated errors under the certified envelopes, writes the spec back to
# TOML and tries other gains.

# %%
import bearcert

spec = bearcert.examples.load("paper-pyramid")  # or bearcert.load_spec("formation.toml")
cert = bearcert.certify(spec, tf=30.0)
cert  # noqa: B018  (a notebook shows the last value: a one-line repr, in Jupyter an HTML view)

# %%
print(cert.verdict, cert.verdict.exit_code)
for step in cert.next_steps:  # what to do next, when there is something to do
    print("next:", step)

# %% [markdown]
# Every number of the certificate, as the `certify --json` document, and the per-follower rows.
# `cert.to_pandas()` gives the same rows as a DataFrame when pandas is installed.

# %%
doc = cert.to_dict()
rows = cert.table()
print(doc["verdict"], doc["time_to_converge"]["certified_from"])
for r in rows:
    print(r["id"], r["rate_validated"], r["rate_exact_local"], r["time_0.1%_certified"])
try:
    frame = cert.to_pandas()
except ImportError as exc:  # pandas is optional
    frame = None
    print(exc)

# %%
import matplotlib  # noqa: E402  (a notebook imports where a cell needs it)

matplotlib.use("Agg")  # in Jupyter: leave the inline backend
ax = cert.plot()  # simulated errors (solid) under the validated envelopes (dashed)

# %% [markdown]
# The spec back to TOML (it reads back to an equal spec), and a variant with other gains.

# %%
text = spec.to_toml()
assert bearcert.parse_spec(text).agents == spec.agents
slower = spec.with_gains(kd=0.5)  # kd > 1/m fails for m = 1
other = bearcert.certify(slower)
print(other)
print(other.next_steps[0])
