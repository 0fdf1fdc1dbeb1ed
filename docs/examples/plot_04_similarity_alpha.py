r"""
The similarity solution against alpha
=====================================

The early transverse wave of the impact is self-similar in :math:`\xi = r / t^{1/2}` (docs/model.md,
part B). Its one parameter is the scaled sphere radius :math:`\alpha = R_s / \ell_*`: alpha = 0 is a point
impactor, large alpha the Wagner limit of classical impact theory, where the contact radius
tends to :math:`\sqrt{3\alpha}`. ``coarsen.similarity.solve`` runs the full surface solve up to
``FULL_SOLVE_MAX`` and the large-alpha asymptotics beyond.
"""

import time

import matplotlib.pyplot as plt
import numpy as np

from coarsen import similarity

alphas = [0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1e3, 1e4]
rows = []
tic = time.perf_counter()
for alpha in alphas:
    r = similarity.solve(alpha)
    rows.append((alpha, r.xi_c, r.xi_m, r.retraction_wrap, r.retraction_noslip))
print(f"{len(alphas)} solves in {time.perf_counter() - tic:.1f} s "
      f"(full solve up to alpha = {similarity.FULL_SOLVE_MAX:g})")
print(f"{'alpha':>8} {'xi_c':>10} {'xi_m':>10} {'R_wrap':>10} {'R_noslip':>10}")
for row in rows:
    print(f"{row[0]:8.3g} {row[1]:10.6f} {row[2]:10.6f} {row[3]:10.6f} {row[4]:10.6f}")

# %%
# Contact radius and wavefront: the wavefront runs ahead of the contact line by an amount that
# shrinks like :math:`\xi_c^{-3}` as alpha grows (the Wagner limit with its tension-wave correction).

a = np.array([r[0] for r in rows])
xi_c = np.array([r[1] for r in rows])
xi_m = np.array([r[2] for r in rows])
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
pos = a > 0
ax1.loglog(a[pos], xi_c[pos], "o-", label="contact xi_c")
ax1.loglog(a[pos], xi_m[pos], "s-", label="wavefront xi_m")
aa = np.geomspace(1, a.max())
ax1.loglog(aa, np.sqrt(3 * aa), "k:", label="Wagner: sqrt(3 alpha)")
ax1.set(xlabel="alpha = R_s / l*", ylabel="xi", title="similarity variables")
ax1.legend(fontsize=8)
ax2.loglog(a[pos], xi_m[pos] - xi_c[pos], "o-")
ax2.set(xlabel="alpha", ylabel="xi_m - xi_c", title="wavefront ahead of the contact")
print(f"point impactor: xi_m = {xi_m[0]:.6f}")
