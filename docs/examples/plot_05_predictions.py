"""
An experiment's predictions in mm and ms
========================================

``coarsen.predict`` takes an experiment in SI units (sheet radius R_f, thickness h, sphere
radius R_s, impact speed V) and returns what the model predicts in mm and ms: the transverse
wavefront (one and two terms), the edge retraction for both contact models, and the wrinkle
wavelength and count from the n = 3/2 wrinkle run. ``coarsen predict`` prints the same.
"""

import matplotlib.pyplot as plt

import coarsen

p = coarsen.predict(R_f=13.30e-3, h=450e-9, R_s=1.25e-3, V=1.11,
                    times_ms=[0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0])
print("scales:", {k: f"{v:.4g}" for k, v in p.scales.items() if isinstance(v, float)})
cols = ["r_m_mm", "u_r_wrap_mm", "wavelength_mm", "n_wrinkles"]
print(p.rows[cols].to_string(float_format=lambda x: f"{x:.4g}"))

# %%
# The wrinkles lengthen while the wave runs out: the wavelength from the wrinkle engine and the
# wavefront from the similarity solution, in the experiment's units.

rows = p.rows
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
ax1.plot(rows.index, rows["r_m_mm"], "o-", label="wavefront r_m")
ax1.set(xlabel="t [ms]", ylabel="r [mm]", title="transverse wave")
ax1.legend(fontsize=8)
ax2.plot(rows.index, rows["wavelength_mm"], "o-")
ax2.set(xlabel="t [ms]", ylabel="wavelength [mm]", title="wrinkle wavelength (n = 3/2 run)")
