"""Scales of the docs/model.md part C example experiment, and what the camera's numbers mean.

The example: R_f = 13.30 mm, h = 450 nm, R_s = 1.25 mm, V = 1.11 m/s; a wrinkle arc at
r = 0.8 R_f imaged over 2.5 ms shows wrinkles coarsening from about 0.3 mm to about 0.6 mm.
This script prints the derived scales, the neglected-effect sizes, the wrinkle length and
time scales, the wrinkle wavenumber k~ that 0.3 mm and 0.6 mm correspond to, and the scaled
times (global t and wrinkle t~) of the camera times 0.5, 1, 2, 2.5 ms (measured from impact).

    python analysis/examples/example_experiment.py [--json]
"""

import json
import sys

from coarsen.experiment.physical import Experiment

CAMERA_MS = (0.5, 1.0, 2.0, 2.5)
MEASURED_MM = (0.3, 0.6)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    exp = Experiment()
    s = exp.scales()
    r_obs = 0.8 * exp.R_f

    k_meas = {mm: s.wavenumber(mm * 1e-3) for mm in MEASURED_MM}
    cam = {
        ms: dict(t=s.to_scaled_time(ms * 1e-3), t_tilde=s.seconds_to_wrinkle_time(ms * 1e-3))
        for ms in CAMERA_MS
    }
    lim = s.validity_limits()
    if "--json" in argv:
        out = s.as_dict()
        out["k_tilde_for_mm"] = {str(k): v for k, v in k_meas.items()}
        out["camera"] = {str(k): v for k, v in cam.items()}
        out["warnings"] = s.warnings()
        print(json.dumps(out, indent=2))
        return

    print("Example experiment (docs/model.md part C)")
    print(f"  R_f = {exp.R_f*1e3:.2f} mm, h = {exp.h*1e9:.0f} nm, R_s = {exp.R_s*1e3:.2f} mm, "
          f"V = {exp.V:.2f} m/s")
    print("Scales")
    print(f"  l*              = {s.l_star*1e3:.4f} mm")
    print(f"  time scale l*/V = {s.time_scale*1e3:.4f} ms")
    print(f"  tension scale   = {s.tension_scale:.4f} N/m   (gamma R_f / l*)")
    print(f"  alpha = R_s/l*  = {s.alpha:.4f}")
    print(f"  B               = {s.B:.4e} N m")
    print(f"  delta           = {s.delta:.4f}")
    print("Wrinkle scales")
    print(f"  length delta l*          = {s.wrinkle_length_scale*1e3:.4f} mm  "
          f"(lambda = 2 pi delta l* / k~)")
    print(f"  time delta^(1/2) l*/V    = {s.wrinkle_time_scale*1e3:.4f} ms per unit t~")
    print("Neglected effects (should be << 1)")
    for k, v in s.neglected_effects().items():
        print(f"  {k:14s} = {v:.3e}")
    print("  warnings:", s.warnings() or "none")
    print("Characteristic times")
    print(f"  wrinkling onset  t_wrinkle = {s.t_wrinkle:.3e}  = {s.t_wrinkle_s*1e3:.3e} ms")
    print(f"  reach the edge   t_edge    = {s.t_edge:.3e}  = {s.t_edge_s*1e3:.3e} ms")
    print(f"  similarity valid for t << {lim.t_global:g}, i.e. t_phys << "
          f"{lim.seconds()['t_global']*1e3:.3f} ms "
          "(and t << (alpha/xi_c)^2, xi_c from coarsen.similarity)")
    print(f"Measured coarsening at r = 0.8 R_f = {r_obs*1e3:.2f} mm")
    for mm, k in k_meas.items():
        print(f"  lambda = {mm:.1f} mm  <->  k~ = {k:.4f}   "
              f"({s.n_wrinkles(k, r_obs):.0f} wrinkles around r)")
    ratio = MEASURED_MM[1] / MEASURED_MM[0]
    print(f"  (naive similarity k* ~ t~^(-2/5) would need a time ratio "
          f"{ratio:.0f}^(5/2) = {ratio**2.5:.2f} for this)")
    print("Camera times")
    print("   t [ms]   global t = t V/l*   wrinkle t~ = t / (delta^(1/2) l*/V)")
    for ms, c in cam.items():
        print(f"   {ms:5.2f}    {c['t']:10.4f}          {c['t_tilde']:10.4f}")


if __name__ == "__main__":
    main()
