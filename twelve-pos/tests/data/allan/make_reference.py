"""Generates sample.csv and the allantools reference values used by
twelve-pos/tests/noise.rs (run once; the outputs are committed):

    pip install allantools==2024.6 numpy
    python3 make_reference.py

sample.csv: 20000 rate samples at 100 Hz (white noise 2e-3 plus a random walk of
1e-5 per sample), written with 17 significant digits. reference.csv: allantools.oadev
(data_type="freq", rate=100, taus="octave") of the values as read back from sample.csv.
"""
import numpy as np
import allantools

rng = np.random.default_rng(2017)
n = 20000
y = 2e-3 * rng.standard_normal(n) + np.cumsum(1e-5 * rng.standard_normal(n)) + 0.98
with open("sample.csv", "w") as f:
    f.write("y\n")
    for v in y:
        f.write(f"{v:.17g}\n")
back = np.loadtxt("sample.csv", skiprows=1)
taus, ad, ade, ns = allantools.oadev(back, rate=100.0, data_type="freq", taus="octave")
with open("reference.csv", "w") as f:
    f.write(f"# allantools {allantools.__version__} oadev(data_type='freq', rate=100, taus='octave')\n")
    f.write("tau_s,oadev,n\n")
    for t, d, k in zip(taus, ad, ns):
        f.write(f"{t:.17g},{d:.17g},{int(k)}\n")
