#!/usr/bin/python3
"""tests/bench/scipy_baseline.py — the paper's Fourier method as a scipy user would write it.

The competitor of issue #5: what a competent user writes instead of calling myoshare. Same
model (paper eqs. 1-8, 14; docs/model.md §1), same objective definitions (Σ∫Mf³ for
`fatigue`, Σ∫a³ for `activation`), read from the same request JSON that myoshare solves (the
canonical form printed by `myoshare validate`, which expands a preset):

- every excitation u_i(t) is a truncated Fourier series, paper eq. (12), order n, base
  frequency ω0 = π/T (myoshare's default; the periodic 2π/T cannot hold a fatiguing load at both
  ends), clamped to [0, 1] in the simulation;
- single shooting: the states (Ma, Mf per muscle; Mr = 1 - Ma - Mf) are integrated by
  scipy.integrate.solve_ivp with the exact piecewise drive of eq. (7), the right-hand side
  vectorised over muscles; the objective is Simpson's rule over the trajectory on a fine grid;
- eq. (14) is enforced at a grid of points as a band |Σ F R - D(t)| <= band·D (default 0.2 %,
  the tolerance myoshare's own Fourier transcription uses): a finite series cannot satisfy an
  *equality* at more points than it has coefficients, and SLSQP's least-squares subproblem
  fails with more equality rows than unknowns; eq. (13) 0 <= u <= 1 at the same points;
- scipy.optimize.minimize(method='SLSQP') with forward-difference gradients, where the 1 + m
  perturbed coefficient vectors are integrated in ONE solve_ivp call (one batched ODE), so a
  gradient costs one integration of a wider system and every perturbation sees the same step
  sequence (much less finite-difference noise than m separate adaptive solves);
- initial guess: the static optimization (eq. 9, min Σ a^3 at each instant, simulated forward
  with fatigue), projected on the Fourier basis by least squares;
- initial state: `holding` (Mf(0) = 0, Ma(0) the steady state of u(0), as myoshare's Fourier
  method) or `rest` (Ma = Mf = 0, the demand ramps linearly over ramp_s; the band applies
  from max(1 s, ramp_s), as in myoshare's verification).

The answer is then checked independently: re-simulated by DOP853 at rtol 1e-11 with a step
bound, the objective recomputed on that trajectory, and the largest relative moment error
|Σ F R - D(t)| / D over a fine grid after the settle time (1 s from rest, 0 holding) — the
quantity of myoshare's verification.max_relative_moment_error.

Usage:
  scipy_baseline.py REQUEST.json [--order N] [--time-limit S] [--maxiter K] [--band B]
                    [--rtol R] [--json OUT]
  scipy_baseline.py --evaluate REQUEST.json RESULT.json   objective and moment error of
                    myoshare's returned excitation samples, by this script's own model code
Prints one JSON object (stdout, or OUT).
"""
import argparse
import json
import math
import sys
import time

import numpy as np
from scipy.integrate import simpson, solve_ivp
from scipy.optimize import minimize


class TimeUp(Exception):
    pass


def arm_at(arm, angle_deg):
    """A moment arm [m] at the elbow angle: a number, or the request's polynomial in the angle
    (docs/model.md, "Moment arms and posture"; the elbow-flexors preset's are)."""
    if not isinstance(arm, dict):
        return arm
    x = math.radians(angle_deg) if arm.get("angle_unit") == "rad" else angle_deg
    x -= arm.get("origin", 0.0)
    r = 0.0
    for c in reversed(arm["coefficients_m"]):
        r = c + x * r
    return r


class Model:
    """The muscles, load and scenario of one canonical request, as numpy arrays."""

    def __init__(self, req):
        ms = req["muscles"]
        self.n = len(ms)
        self.names = [m["name"] for m in ms]
        self.f0 = np.array([m["f0max_n"] for m in ms])
        angle = req["load"]["elbow_angle_deg"]
        self.arm = np.array([arm_at(m["moment_arm_m"], angle) for m in ms])
        fl, fv = [], []
        for m in ms:
            l = m.get("fibre_length_norm", 1.0)
            v = m.get("fibre_velocity_norm", 0.0)
            fl.append(math.exp(-((l - 1.0) ** 2) / 0.45))
            af, flen = 0.25, 1.4
            if v <= 0.0:
                fv.append((1.0 + v) / (1.0 - v / af))
            else:
                k = 2.0 * (1.0 + 1.0 / af) / (flen - 1.0)
                fv.append((1.0 + v * k * flen) / (1.0 + v * k))
        self.gain = self.f0 * np.array(fl) * np.array(fv) * self.arm  # N m per unit a (1 - Mf)
        fat = [m.get("fatigue", {}) for m in ms]
        self.kf = np.array([f.get("kf", 0.016) for f in fat])
        self.kr = np.array([f.get("kr", 0.0024) for f in fat])
        self.ld = np.array([f.get("ld", 60.0) for f in fat])
        self.lr = np.array([f.get("lr", 60.0) for f in fat])
        rec = [m.get("recruitment", {}) for m in ms]
        self.ra = np.array([r.get("a", 0.5) for r in rec])
        self.rb = np.array([r.get("b", 0.5) for r in rec])
        self.reverse = np.array([r.get("order", "normal") == "reverse" for r in rec])
        load = req["load"]
        self.demand = (load["weight_n"] * load["com_distance_m"]
                       * math.sin(math.radians(load.get("elbow_angle_deg", 90.0))))
        self.T = float(req["horizon_s"])
        obj = req["objective"]
        self.kind = obj["kind"]
        self.p = int(obj.get("exponent", 3))
        init = req.get("initial_state", {"kind": "holding"})
        self.rest = init.get("kind", "holding") == "rest"
        self.ramp = float(init.get("ramp_s", 1.0)) if self.rest else 0.0
        self.settle = max(1.0, self.ramp) if self.rest else 0.0

    def activation(self, ma):
        """eq. (3) and its mirror for reverse recruitment; ma (..., n)."""
        a, b = self.ra, self.rb
        normal = a * ma * ma + b * ma
        rev = (2.0 * a + b) * ma - a * ma * ma
        return np.where(self.reverse, rev, normal)

    def activation_inverse(self, act):
        """Ma with activation(Ma) = act, act in [0, 1]."""
        a, b = self.ra, self.rb
        out = np.empty_like(act)
        for i in range(self.n):
            if self.reverse[i]:  # a_rev(M) = 1 - a(1 - M) with a(1) = a + b
                y = (a[i] + b[i]) - act[..., i]
                m = self._solve_normal(a[i], b[i], y)
                out[..., i] = 1.0 - m
            else:
                out[..., i] = self._solve_normal(a[i], b[i], act[..., i])
        return np.clip(out, 0.0, 1.0)

    @staticmethod
    def _solve_normal(a, b, y):
        if abs(a) < 1e-12:
            return y / b
        return (-b + np.sqrt(np.maximum(b * b + 4.0 * a * y, 0.0))) / (2.0 * a)

    def demand_at(self, t):
        t = np.asarray(t, dtype=float)
        if self.rest and self.ramp > 0.0:
            return self.demand * np.minimum(t / self.ramp, 1.0)
        return np.full_like(t, self.demand)

    def moment(self, ma, mf):
        return np.sum(self.gain * self.activation(ma) * (1.0 - mf), axis=-1)

    def rhs_batched(self, u, ma, mf):
        """eqs. (4), (6), (7) for arrays (..., n): returns dMa, dMf."""
        mr = 1.0 - ma - mf
        c = np.where(u < ma, self.lr * (u - ma),
                     np.where(u < ma + mr, self.ld * (u - ma), self.ld * mr))
        return c - self.kf * ma, self.kf * ma - self.kr * mf


class Fourier:
    """u_i(t) = α0 + Σ_j α_j sin(j ω0 t) + β_j cos(j ω0 t), coefficients x (n, 2 order + 1)."""

    def __init__(self, order, T):
        self.order = order
        self.w0 = math.pi / T
        self.m = 2 * order + 1

    def basis(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        cols = [np.ones_like(t)]
        for j in range(1, self.order + 1):
            cols.append(np.sin(j * self.w0 * t))
            cols.append(np.cos(j * self.w0 * t))
        return np.stack(cols, axis=-1)  # (len t, m)


def simulate(model, u_of_t, x0ma, x0mf, t_eval, rtol, atol, method="LSODA", max_step=np.inf):
    """Integrates B independent copies (x0ma, x0mf of shape (B, n)); u_of_t(t) -> (B, n).
    Returns ma, mf of shape (len t_eval, B, n), or raises RuntimeError. The state is
    interleaved (Ma, Mf per muscle and copy), so its Jacobian is banded (one sub- and one
    super-diagonal): LSODA's stiff mode then builds it from 3 evaluations, not 2 B n."""
    B, n = x0ma.shape

    def f(t, y):
        y = y.reshape(B, n, 2)
        u = np.clip(u_of_t(t), 0.0, 1.0)
        dma, dmf = model.rhs_batched(u, y[..., 0], y[..., 1])
        return np.stack((dma, dmf), axis=-1).ravel()

    y0 = np.stack((x0ma, x0mf), axis=-1).ravel()
    extra = {"lband": 1, "uband": 1} if method == "LSODA" else {}
    sol = solve_ivp(f, (0.0, model.T), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                    max_step=max_step, **extra)
    if not sol.success:
        raise RuntimeError(sol.message)
    y = sol.y.T.reshape(len(t_eval), B, n, 2)
    return y[..., 0], y[..., 1]


def index_values(model, t, ma, mf):
    """Table 2 indices Σ∫Mf^p dt and Σ∫a^p dt by Simpson's rule; arrays (len t, ..., n)."""
    fat = simpson(np.sum(mf ** model.p, axis=-1), x=t, axis=0)
    act = simpson(np.sum(model.activation(ma) ** model.p, axis=-1), x=t, axis=0)
    return fat, act


def static_guess(model, t):
    """eq. (9) at every instant with the fatigue of the static history: a_i = min(a_max,
    (μ g_i)^(1/(p-1))) with a bisection on μ; Ma held at the target, so u ≈ Ma (1 + kf/L)."""
    n, p = model.n, model.p
    mf = np.zeros(n)
    act_max_at = lambda mf: model.activation(np.maximum(1.0 - mf, 0.0))
    us = np.zeros((len(t), n))
    for k, tk in enumerate(t):
        g = model.gain * (1.0 - mf)
        amax = act_max_at(mf)
        d = float(model.demand_at(tk))
        lo, hi = 0.0, 1.0
        while np.sum(g * np.minimum(amax, (hi * g) ** (1.0 / (p - 1)))) < d and hi < 1e30:
            hi *= 2.0
        for _ in range(80):
            mu = 0.5 * (lo + hi)
            if np.sum(g * np.minimum(amax, (mu * g) ** (1.0 / (p - 1)))) < d:
                lo = mu
            else:
                hi = mu
        a = np.minimum(amax, (hi * g) ** (1.0 / (p - 1)))
        ma = model.activation_inverse(a[None, :])[0]
        us[k] = np.clip(ma * (1.0 + model.kf / model.ld), 0.0, 1.0)
        if k + 1 < len(t):  # Mf with Ma held: dMf = kf Ma - kr Mf, exact for the step
            h = t[k + 1] - tk
            e = np.exp(-model.kr * h)
            mfe = np.where(model.kr > 0, model.kf * ma / np.maximum(model.kr, 1e-300), 0.0)
            mf = np.where(model.kr > 0, mfe + (mf - mfe) * e, mf + model.kf * ma * h)
    return us


class Baseline:
    def __init__(self, model, order, band, rtol, n_points, deadline):
        self.model, self.band, self.rtol = model, band, rtol
        self.atol = rtol * 1e-2
        self.basis_obj = Fourier(order, model.T)
        self.m = self.basis_obj.m
        self.nx = model.n * self.m
        self.deadline = deadline
        # quadrature grid (Simpson, odd number of points) and constraint points
        nq = max(201, int(50 * model.T)) | 1
        self.tq = np.linspace(0.0, model.T, nq)
        tc = np.linspace(0.0, model.T, n_points)
        self.tc = tc[tc >= model.settle - 1e-12] if model.rest else tc
        self.t_all = np.union1d(self.tq, self.tc)
        self.iq = np.searchsorted(self.t_all, self.tq)
        self.ic = np.searchsorted(self.t_all, self.tc)
        self.phi_c = self.basis_obj.basis(self.tc)  # (nc, m)
        self.cache_x = None
        self.scale = 1.0
        self.n_sim = 0
        self.fd_step = 1e-6

    def coeffs(self, xb):
        return xb.reshape(xb.shape[0], self.model.n, self.m)

    def run(self, xb):
        """Simulates a batch xb (B, nx): returns objective (B,) and constraint values (B, nc2)."""
        if time.monotonic() > self.deadline:
            raise TimeUp()
        mdl = self.model
        c = self.coeffs(xb)  # (B, n, m)
        basis = self.basis_obj

        def u_of_t(t):
            return c @ basis.basis(t)[0]  # (B, n)

        if mdl.rest:
            ma0 = np.zeros((xb.shape[0], mdl.n))
        else:
            u0 = np.clip(u_of_t(0.0), 0.0, 1.0)
            ma0 = mdl.ld * u0 / (mdl.ld + mdl.kf)
        ma, mf = simulate(mdl, u_of_t, ma0, np.zeros_like(ma0), self.t_all, self.rtol,
                          self.atol)
        self.n_sim += 1
        fat, act = index_values(mdl, self.tq, ma[self.iq], mf[self.iq])
        obj = fat if mdl.kind == "fatigue" else act
        mom = mdl.moment(ma[self.ic], mf[self.ic])  # (nc, B)
        rel = (mom - mdl.demand_at(self.tc)[:, None]) / mdl.demand
        u = np.einsum("km,bim->bki", self.phi_c, c)  # (B, nc, n)
        cons = np.concatenate((self.band - rel.T, self.band + rel.T,
                               u.reshape(xb.shape[0], -1), 1.0 - u.reshape(xb.shape[0], -1)),
                              axis=1)
        impulse = simpson(rel, x=self.tc, axis=0) / (self.tc[-1] - self.tc[0])  # (B,)
        return obj, cons, impulse

    def evaluate(self, x):
        """objective, constraints and their forward-difference derivatives, cached per x."""
        if self.cache_x is not None and np.array_equal(x, self.cache_x):
            return
        h = self.fd_step * np.maximum(1.0, np.abs(x))
        xb = np.vstack([x, x + np.diag(h)])
        obj, cons, imp = self.run(xb)
        self.cache_x = x.copy()
        self.f = obj[0]
        self.g = cons[0]
        self.e = imp[:1]
        self.df = (obj[1:] - obj[0]) / h
        self.dg = ((cons[1:] - cons[0]) / h[:, None]).T
        self.de = ((imp[1:] - imp[0]) / h)[None, :]

    def fun(self, x):
        self.evaluate(x)
        return self.f / self.scale

    def jac(self, x):
        self.evaluate(x)
        return self.df / self.scale

    def cons(self, x):
        self.evaluate(x)
        return self.g

    def cons_jac(self, x):
        self.evaluate(x)
        return self.dg

    def eq(self, x):
        self.evaluate(x)
        return self.e

    def eq_jac(self, x):
        self.evaluate(x)
        return self.de


def verify(model, basis, coeffs, points_per_s=200):
    """Independent check: tight DOP853 re-simulation, objective and moment error."""
    n_t = int(points_per_s * model.T) + 1
    t = np.linspace(0.0, model.T, n_t | 1)

    def u_of_t(tt):
        return (coeffs @ basis.basis(tt)[0])[None, :]

    if model.rest:
        ma0 = np.zeros((1, model.n))
    else:
        u0 = np.clip(u_of_t(0.0), 0.0, 1.0)
        ma0 = model.ld * u0 / (model.ld + model.kf)
    ma, mf = simulate(model, u_of_t, ma0, np.zeros_like(ma0), t, 1e-11, 1e-13, method="DOP853",
                      max_step=0.01)
    return check_trajectory(model, t, ma[:, 0], mf[:, 0])


def check_trajectory(model, t, ma, mf):
    fat, act = index_values(model, t, ma, mf)
    mom = model.moment(ma, mf)
    rel = np.abs(mom - model.demand_at(t)) / model.demand
    after = t >= model.settle - 1e-12
    return {"fatigue_s": float(fat), "activation_s": float(act),
            "objective": float(fat if model.kind == "fatigue" else act),
            "max_relative_moment_error": float(np.max(rel[after]))}


def solve(req, order, time_limit, maxiter, band, rtol, n_points, ftol):
    model = Model(req)
    t0 = time.monotonic()
    cpu0 = time.process_time()
    bl = Baseline(model, order, band, rtol, n_points, t0 + time_limit)
    # initial guess: the static strategy, least squares on the basis
    tg = np.linspace(0.0, model.T, 401)
    us = static_guess(model, tg)
    phi = bl.basis_obj.basis(tg)
    x0 = np.linalg.lstsq(phi, us, rcond=None)[0].T.ravel()  # (n, m) row-major
    out = {"method": "scipy SLSQP, Fourier order %d, solve_ivp LSODA rtol %g" % (order, rtol),
           "order": order, "variables": bl.nx, "constraint_points": int(len(bl.tc)),
           "band": band, "maxiter": maxiter, "ftol": ftol, "time_limit_s": time_limit}
    state = {"x": x0, "nit": 0}

    def callback(xk, *args):
        state["x"] = np.array(xk)
        state["nit"] += 1

    try:
        bl.evaluate(x0)
        bl.scale = max(abs(bl.f), 1e-12)
        res = minimize(bl.fun, x0, jac=bl.jac, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": bl.cons, "jac": bl.cons_jac},
                                    {"type": "eq", "fun": bl.eq, "jac": bl.eq_jac}],
                       options={"maxiter": maxiter, "ftol": ftol}, callback=callback)
        x = res.x
        out["converged"] = bool(res.success)
        out["status"] = "converged" if res.success else "not_converged"
        out["message"] = str(res.message)
        out["iterations"] = int(res.nit)
    except TimeUp:
        x = state["x"]
        out["converged"] = False
        out["status"] = "time_limit"
        out["message"] = "time limit of %g s reached" % time_limit
        out["iterations"] = state["nit"]
    except RuntimeError as e:  # the integrator failed
        x = state["x"]
        out["converged"] = False
        out["status"] = "error"
        out["message"] = "solve_ivp: %s" % e
        out["iterations"] = state["nit"]
    out["wall_time_s"] = time.monotonic() - t0
    out["cpu_time_s"] = time.process_time() - cpu0
    out["simulations"] = bl.n_sim
    coeffs = x.reshape(model.n, bl.m)
    if bl.cache_x is not None and np.array_equal(x, bl.cache_x):
        out["objective_optimizer"] = float(bl.f)
        out["max_violation_optimizer"] = float(max(0.0, -np.min(bl.g), abs(bl.e[0])))
    out["verification"] = verify(model, bl.basis_obj, coeffs)
    out["objective"] = out["verification"]["objective"]
    out["fatigue_s"] = out["verification"]["fatigue_s"]
    out["activation_s"] = out["verification"]["activation_s"]
    out["max_relative_moment_error"] = out["verification"]["max_relative_moment_error"]
    out["coefficients"] = coeffs.tolist()
    return out


def evaluate_result(req, result):
    """Simulates myoshare's returned excitation samples (linear between samples) with this
    script's model and integrator, and integrates the indices on the result's own samples."""
    model = Model(req)
    t = np.array(result["time_s"], dtype=float)
    u = np.array([m["excitation"] for m in result["muscles"]]).T  # (len t, n)
    ma_r = np.array([m["active"] for m in result["muscles"]]).T
    mf_r = np.array([m["fatigued"] for m in result["muscles"]]).T

    def u_of_t(tt):
        return np.array([np.interp(tt, t, u[:, i]) for i in range(model.n)])[None, :]

    ma0 = ma_r[0][None, :]
    ma, mf = simulate(model, u_of_t, ma0, mf_r[0][None, :], t, 1e-10, 1e-12, method="DOP853",
                      max_step=float(np.min(np.diff(t))))
    sim = check_trajectory(model, t, ma[:, 0], mf[:, 0])
    own = check_trajectory(model, t, ma_r, mf_r)
    return {"simulated": sim, "returned_states": own}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("request")
    ap.add_argument("result", nargs="?")
    ap.add_argument("--evaluate", action="store_true")
    ap.add_argument("--order", type=int, default=5)
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--maxiter", type=int, default=200)
    ap.add_argument("--band", type=float, default=0.002)
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--ftol", type=float, default=1e-7)
    ap.add_argument("--points", type=int, default=0,
                    help="constraint points (default 10 per second, at least 101)")
    ap.add_argument("--json")
    a = ap.parse_args()
    with open(a.request) as f:
        req = json.load(f)
    if a.evaluate:
        with open(a.result) as f:
            out = evaluate_result(req, json.load(f))
    else:
        pts = a.points or max(101, int(10 * float(req["horizon_s"])) + 1)
        out = solve(req, a.order, a.time_limit, a.maxiter, a.band, a.rtol, pts, a.ftol)
    text = json.dumps(out)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
