"""The online friction estimate of ``flatness`` against the road's true peak, and the stops it gives.

Road unknown (``controller.params.model.road = "estimate"``, the default), prior dry. For each
stop and each estimator (``rls``, ``xbs``): how long after the brake application (or after the
car crosses a mu-jump) the estimated peak friction stays within 5 % of the true steady peak,
the largest error from 0.5 s on, and the stop (d/d_ideal, R13-H adhesion utilisation, lock
time above 15 km/h). ``docs/friction-estimation.md`` §6-7. Run from the repository root::

    python examples/friction_estimate_table.py
    python examples/friction_estimate_table.py --stops emergency-wet,mu-jump-low-high --kinds rls
"""

from __future__ import annotations

import argparse

import numpy as np

STOPS = ("emergency-dry", "emergency-wet", "emergency-snow", "emergency-ice", "mu-jump-high-low",
         "mu-jump-low-high", "noisy-emergency-dry")


def convergence(sc, res) -> list[tuple[str, float, float]]:  # type: ignore[no-untyped-def]
    """``(event, time to stay within 5 %, max error after 0.5 s)`` from the onset and each jump."""
    from flatbrake.report.fig_friction import true_peak_mu
    from flatbrake.tyre.surfaces import surface_params
    from flatbrake.vehicle.road import contact_length
    from flatbrake.vehicle.tyre_spec import TyreSpec

    t = np.asarray(res.t)
    vx = np.asarray(res.vehicle["vx"])
    x = np.asarray(res.vehicle["x"])
    est = np.asarray(res.vehicle["mu_peak_est"])
    err = est / true_peak_mu(sc, res) - 1.0
    live = vx > 3.0
    onset = t[np.argmax(np.asarray(res.vehicle["decel_request"]) > 0.0)]
    events = [("onset", onset)] + [(f"jump at {s.start:g} m", t[np.argmax(x >= s.start)])
                                   for s in sc.road.segments[1:]]
    end = t[live][-1] if live.any() else t[-1]
    # a window ends when the front of the contact patch (length L) reaches the next boundary:
    # from there the tyre sees the blend of the two surfaces (docs/plants.md), the truth here
    # the surface at the contact centre
    surfaces = [surface_params(s.surface) for s in sc.road.segments]
    half = 0.5 * contact_length(TyreSpec(kind=sc.tyre.kind), surfaces)
    ends = [t[np.argmax(x + half >= s.start)] for s in sc.road.segments[1:]] + [end]
    out = []
    for i, (label, a) in enumerate(events):
        b = ends[i]
        sel = (t >= a) & (t < b) & live
        bad = sel & (np.abs(err) > 0.05)
        late = sel & (t > a + 0.5)
        out.append((label, float(t[bad].max() - a) if bad.any() else 0.0,
                    float(np.max(np.abs(err[late]))) if late.any() else float("nan")))
    return out


def main() -> None:
    from flatbrake.experiments.run import load_scenario, run_scenario
    from flatbrake.experiments.summary import summary

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stops", default=",".join(STOPS))
    ap.add_argument("--kinds", default="rls,xbs")
    args = ap.parse_args()
    print("| stop | estimator | event | within 5 % after s | max error after 0.5 s % | d/d_ideal "
          "| adhesion util. | lock >15 km/h s |")
    print("|" + " --- |" * 8)
    for name in args.stops.split(","):
        for kind in args.kinds.split(","):
            sc = load_scenario(name, controller="flatness",
                               overrides=[f"controller.params.estimator.kind={kind}"])
            res = run_scenario(sc)
            s = summary(res, sc)
            for label, tc, emax in convergence(sc, res):
                print(f"| {name} | {kind} | {label} | {tc:.3f} | {100 * emax:.2f} "
                      f"| {s['distance_ratio']:.4f} "
                      f"| {s['adhesion_utilisation'] or float('nan'):.3f} | {s['wheel_lock_time_s']:.3f} |",
                      flush=True)


if __name__ == "__main__":
    main()
