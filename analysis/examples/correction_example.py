"""First correction and impactor deceleration for the example experiment.

(``docs/model.md``, part C.)

Run:  OPENBLAS_NUM_THREADS=1 python analysis/examples/correction_example.py [--fd]

Prints xi_c1, xi_m1 (with the convergence check of ``correction_summary``), the one- and
two-term wavefront r_m in mm at 0.1, 0.2, 0.5, 1 and 2.5 ms, the deceleration bracket B, t_dec
in ms and the speed lost by 1 ms. ``--fd`` adds the 2-D finite-difference refinement study of
the correction (independent check; about a minute).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from coarsen.experiment.physical import Experiment
from coarsen.similarity.summary import correction_summary


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--fd", action="store_true", help="also run the 2-D FD refinement study")
    ap.add_argument("--json", action="store_true", help="print the summary dict as JSON")
    args = ap.parse_args(argv)

    ex = Experiment()
    sc = ex.scales()
    rho_ratio = ex.rho / ex.rho_s
    s = correction_summary(sc.alpha, rho_ratio, sc.gravity)
    ms = sc.time_scale * 1e3
    print(f"example experiment: R_f = {ex.R_f * 1e3:.2f} mm, h = {ex.h * 1e9:.0f} nm, "
          f"R_s = {ex.R_s * 1e3:.2f} mm, V = {ex.V:.2f} m/s")
    print(f"  l* = {sc.l_star * 1e3:.4f} mm, l*/V = {ms:.4f} ms, alpha = {sc.alpha:.5f}, "
          f"rho/rho_s = {rho_ratio:.5f}, g l*/V^2 = {sc.gravity:.5f}")
    conv = s["convergence"]
    print(f"leading order: xi_c0 = {s['xi_c0']:.7f}, xi_m0 = {s['xi_m0']:.7f}")
    print(f"first correction: xi_c1 = {s['xi_c1']:.7f}  (agrees to {conv['xi_c1_digits']:.1f} "
          f"digits with the check resolution), xi_m1 = {s['xi_m1']:.7f}  "
          f"({conv['xi_m1_digits']:.1f} digits)")
    print(f"  H1'(xi_c0) = {s['H1_prime_c']:.7f}; the second term equals the first at "
          f"t = {s['t_contact_correction_O1']:.3g} (contact) and "
          f"{s['t_wavefront_correction_O1']:.3g} (wavefront)")
    lim = sc.validity_limits(s["xi_c0"])
    print(f"validity of the similarity solution: t << 1 ({ms:.3f} ms) and "
          f"t << (alpha/xi_c)^2 = {lim.t_contact:.3f} ({lim.t_contact * ms:.3f} ms)")
    print()
    print(f"{'t [ms]':>7} {'t [scaled]':>10} {'r_m 1-term [mm]':>16} {'r_m 2-term [mm]':>16} "
          f"{'diff [mm]':>10} {'r_c 1-term':>11} {'r_c 2-term':>11}")
    for t_ms in (0.1, 0.2, 0.5, 1.0, 2.5):
        t = t_ms / ms
        r1 = s["xi_m0"] * np.sqrt(t)
        r2 = r1 + s["xi_m1"] * t
        c1 = s["xi_c0"] * np.sqrt(t)
        c2 = c1 + s["xi_c1"] * t
        flag = "" if t < lim.t_max else "   (beyond the validity limit t_max)"
        print(f"{t_ms:7.2f} {t:10.4f} {sc.to_mm(r1):16.5f} {sc.to_mm(r2):16.5f} "
              f"{sc.to_mm(r2 - r1):10.5f} {sc.to_mm(c1):11.5f} {sc.to_mm(c2):11.5f}{flag}")
    print()
    B, tdec = s["B"], s["t_dec"]
    r = s["B_routes"]
    print(f"deceleration bracket B = {B:.7f}  (by parts {r['parts']:.7f}, far-field tail "
          f"15/4 A3 = {r['momentum']:.7f}; {conv['B_digits']:.1f} digits vs check resolution)")
    print(f"t_dec = alpha^2 ((2/5)(rho/rho_s) B)^(-2/3) = {tdec:.4f} scaled = {tdec * ms:.3f} ms")
    t1 = 1.0 / ms
    lost = s["speed_coefficient"] * t1 ** 1.5 - sc.gravity * t1
    dec_only = s["speed_coefficient"] * t1 ** 1.5
    print(f"speed lost by 1 ms (t = {t1:.4f}): dz/dt + 1 = {lost:.5f} V = {lost * ex.V:.4f} m/s "
          f"(deceleration {dec_only:.5f}, gravity {-sc.gravity * t1:.5f})")
    if args.json:
        print(json.dumps(s, indent=1, default=float))
    if args.fd:
        from coarsen.reference.fd2d_correction import (solve_point_correction_fd,
                                                        solve_sphere_correction_fd)
        from coarsen.similarity.correction import solve_correction

        print("\n2-D finite-difference check (second order; BIE values for reference)")
        pt = solve_correction(0.0)
        print(f"point impactor: BIE xi_m1 = {pt.xi_m1:.6f}")
        prev = None
        for scale in (2.0, 1.0, 0.5):
            f = solve_point_correction_fd(scale=scale)
            extra = ("" if prev is None else
                     f"  Richardson {f.xi_m1 + (f.xi_m1 - prev) / 3:.6f}")
            print(f"  scale {scale:4}: xi_m1 = {f.xi_m1:.6f}  error {f.xi_m1 - pt.xi_m1:+.2e}"
                  f"{extra}")
            prev = f.xi_m1
        print(f"sphere alpha = {sc.alpha:.5f} (xi_c0 from BIE): BIE xi_c1 = {s['xi_c1']:.6f}, "
              f"xi_m1 = {s['xi_m1']:.6f}")
        for scale in (2.0, 1.0, 0.5, 0.25):
            f = solve_sphere_correction_fd(sc.alpha, s["xi_c0"], scale=scale)
            print(f"  scale {scale:4}: xi_c1 = {f.xi_c1:.6f} ({f.xi_c1 - s['xi_c1']:+.2e}), "
                  f"xi_m1 = {f.xi_m1:.6f} ({f.xi_m1 - s['xi_m1']:+.2e}), "
                  f"slope mismatch {f.slope_mismatch:+.1e}")


if __name__ == "__main__":
    main()
