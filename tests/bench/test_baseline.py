#!/usr/bin/python3
"""tests/bench/test_baseline.py — the scipy baseline of the benchmark is a correct competitor.

The comparison in tests/bench/run is only worth something if the baseline solves the same
problem and measures it the same way. Checked here, on short small cases:

1. Same model and same objective definitions: myoshare's returned trajectories (Fourier, whose
   returned states are an exact simulation of the returned excitation) are fed to the
   baseline's own model code. (a) Its Simpson integrals of Σ Mf³ and Σ a³ over our returned
   states equal our reported indices; (b) its integrator, driven by our excitation samples
   from our initial state, reproduces our states, our indices and our continuous-time moment
   error. (a) also for a collocation result.
2. Its own answers are measured honestly, wherever SLSQP stops (its path depends on the
   machine's BLAS, so convergence is reported, not required): its reported moment error (from
   its tight re-simulation) agrees with an independent re-simulation done here by a different
   integrator (Radau), its optimizer's own objective agrees with the re-simulated one, the
   constraint values it gives the optimizer are the moment band and u in [0, 1] of that
   trajectory, and, when it does converge, the error stays within the band.

Usage: test_baseline.py MYOSHARE_EXE SOURCE_ROOT   (exit 77 without numpy/scipy)
"""
import json
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
    from scipy.integrate import solve_ivp  # noqa: F401
except ImportError:
    print("numpy/scipy not installed (python3-scipy): skipped")
    sys.exit(77)

failures = 0


def check(cond, what):
    global failures
    print("%s  %s" % ("ok  " if cond else "FAIL", what))
    if not cond:
        failures += 1


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def main():
    exe, root = sys.argv[1], sys.argv[2]
    sys.path.insert(0, os.path.join(root, "tests", "bench"))
    import scipy_baseline as sb

    tmp = tempfile.mkdtemp(prefix="myo-baseline-")

    def canonical(req):
        path = os.path.join(tmp, "req.json")
        with open(path, "w") as f:
            json.dump(req, f)
        out = subprocess.run([exe, "validate", path], capture_output=True, text=True, check=True)
        return json.loads(out.stdout)

    def ours(req):
        path = os.path.join(tmp, "req.json")
        with open(path, "w") as f:
            json.dump(req, f)
        out = subprocess.run([exe, "solve", path], capture_output=True, text=True, check=True)
        return json.loads(out.stdout)

    # 1. our answers through the baseline's model code
    # the preset, and a set with reverse recruitment, another curve and fl, fv != 1
    mixed = [{"name": "N", "f0max_n": 700.0, "moment_arm_m": 0.05},
             {"name": "R", "f0max_n": 600.0, "moment_arm_m": 0.03, "fibre_length_norm": 1.1,
              "recruitment": {"order": "reverse", "a": 0.3, "b": 0.7}},
             {"name": "V", "f0max_n": 300.0, "moment_arm_m": 0.06, "fibre_velocity_norm": -0.05}]
    for kind, method, init, muscles in (("activation", "fourier", "holding", None),
                                        ("fatigue", "fourier", "holding", None),
                                        ("fatigue", "fourier", "rest", None),
                                        ("fatigue", "collocation", "holding", None),
                                        ("activation", "fourier", "holding", mixed),
                                        ("fatigue", "collocation", "rest", mixed)):
        req = {"objective": {"kind": kind}, "horizon_s": 6,
               "discretization": {"method": method, "order": 3, "intervals": 60},
               "initial_state": {"kind": init}, "output": {"sample_interval_s": 0.0025}}
        if muscles is None:
            req["preset"] = "elbow-flexors"
        else:
            req["muscles"] = muscles
            req["load"] = {"weight_n": 118.78, "com_distance_m": 0.279}
        if method == "collocation":
            del req["discretization"]["order"]
        creq = canonical(req)
        res = ours(creq)
        name = "%s %s %s%s" % (kind, method, init, "" if muscles is None else " (mixed set)")
        check(res["solver"]["status"] == "optimal", "%s: ours optimal" % name)
        ev = sb.evaluate_result(creq, res)
        own, sim = ev["returned_states"], ev["simulated"]
        fat, act = res["indices"]["fatigue_s"], res["indices"]["activation_s"]
        # (a) the definitions: the same integrals of our own returned states
        check(rel(own["fatigue_s"], fat) < 1e-4 and rel(own["activation_s"], act) < 1e-4,
              "%s: baseline's Σ∫Mf³ %.6g, Σ∫a³ %.6g on our states = ours %.6g, %.6g"
              % (name, own["fatigue_s"], own["activation_s"], fat, act))
        obj = res["solver"]["objective"]
        check(rel(own["objective"], obj) < 1e-4,
              "%s: baseline's objective %.6g = our solver.objective %.6g"
              % (name, own["objective"], obj))
        if method != "fourier":
            continue
        # (b) the dynamics: its integrator driven by our excitation reproduces our answer
        check(rel(sim["fatigue_s"], fat) < 2e-3 and rel(sim["activation_s"], act) < 2e-3,
              "%s: simulated by the baseline: Σ∫Mf³ %.6g, Σ∫a³ %.6g vs ours %.6g, %.6g"
              % (name, sim["fatigue_s"], sim["activation_s"], fat, act))
        ours_err = res["verification"]["max_relative_moment_error"]
        check(abs(sim["max_relative_moment_error"] - ours_err) < 3e-4,
              "%s: moment error %.3e by the baseline vs %.3e by our verification"
              % (name, sim["max_relative_moment_error"], ours_err))

    # 2. the baseline's own answer, re-measured here. SLSQP's path depends on the machine's
    # BLAS (the libblas.so.3 alternative changes its iterates), so nothing below asks it to
    # converge or to stop at a given iteration: every check holds at whatever point it stops,
    # and each compares the baseline's own measurement with an independent one.
    creq = canonical({"preset": "elbow-flexors", "objective": {"kind": "activation"},
                      "horizon_s": 4, "initial_state": {"kind": "holding"}})
    band, order, n_points, rtol = 0.002, 3, 41, 1e-6
    # no time limit (a loaded machine must not change the outcome): maxiter bounds it
    out = sb.solve(creq, order=order, time_limit=float("inf"), maxiter=100, band=band,
                   rtol=rtol, n_points=n_points, ftol=1e-7)
    print("info  baseline on activation, 4 s, order 3: %s after %d iterations (%s)"
          % (out["status"], out["iterations"], out["message"]))
    check(out["status"] in ("converged", "not_converged"),
          "baseline ran to an answer (no integrator failure): %s" % out["status"])
    err = out["max_relative_moment_error"]
    if out["converged"]:
        check(err <= 1.5 * band, "converged, so its moment error %.3e is within its band %g "
              "(between the constraint points it may exceed it a little)" % (err, band))
    model = sb.Model(creq)
    coeffs = np.array(out["coefficients"])
    basis = sb.Fourier(order, model.T)
    t = np.linspace(0.0, model.T, 4001)

    def u_of_t(tt):
        return (coeffs @ basis.basis(tt)[0])[None, :]

    u0 = np.clip(u_of_t(0.0), 0.0, 1.0)
    ma, mf = sb.simulate(model, u_of_t, model.ld * u0 / (model.ld + model.kf), np.zeros_like(u0),
                         t, 1e-10, 1e-12, method="Radau", max_step=0.005)
    again = sb.check_trajectory(model, t, ma[:, 0], mf[:, 0])
    check(abs(again["max_relative_moment_error"] - err) < 1e-5,
          "its moment error %.4e re-measured by Radau here: %.4e"
          % (err, again["max_relative_moment_error"]))
    check(rel(again["objective"], out["objective"]) < 1e-5,
          "its objective %.8g re-measured here: %.8g" % (out["objective"], again["objective"]))
    check(rel(out["objective_optimizer"], out["objective"]) < 1e-4,
          "its optimizer's own quadrature %.8g agrees with the re-simulation %.8g"
          % (out["objective_optimizer"], out["objective"]))
    # what the optimizer was given as constraints is the band on eq. 14 and u in [0, 1]: its
    # constraint values at the final point, against the Radau trajectory at its points
    bl = sb.Baseline(model, order, band, rtol, n_points, float("inf"))
    x = coeffs.ravel()
    bl.evaluate(x)
    tc = bl.tc
    ic = np.rint(tc / (t[1] - t[0])).astype(int)
    check(np.max(np.abs(t[ic] - tc)) < 1e-12, "the constraint points lie on the Radau grid")
    relm = (model.moment(ma[ic, 0], mf[ic, 0]) - model.demand_at(tc)) / model.demand
    nc = len(tc)
    g = bl.g
    uc = basis.basis(tc) @ coeffs.T  # (nc, n)
    check(np.max(np.abs(g[:nc] - (band - relm))) < 1e-5 and
          np.max(np.abs(g[nc:2 * nc] - (band + relm))) < 1e-5,
          "its moment-band rows are band -+ the relative moment error at its %d points "
          "(largest difference %.2e)" % (nc, max(np.max(np.abs(g[:nc] - (band - relm))),
                                              np.max(np.abs(g[nc:2 * nc] - (band + relm))))))
    check(np.allclose(g[2 * nc:2 * nc + uc.size], uc.ravel(), atol=1e-12) and
          np.allclose(g[2 * nc + uc.size:], 1.0 - uc.ravel(), atol=1e-12),
          "its excitation rows are u and 1 - u at its points")
    feasible = bool(np.min(g) >= -1e-6)
    check(feasible == (np.max(np.abs(relm)) <= band + 1e-6 and np.min(uc) >= -1e-6 and
                       np.max(uc) <= 1.0 + 1e-6),
          "its feasibility verdict (%s) is the independent one" % feasible)
    print("%d failed" % failures)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
