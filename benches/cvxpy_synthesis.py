#!/usr/bin/env python3
"""cvxpy + Clarabel peer of dpcs-lmi's synthesis, on the same LMIs and the same search.

Usage:
    cargo run --release --example design_controllers -- --json > /tmp/design.json
    OPENBLAS_NUM_THREADS=1 python3 benches/cvxpy_synthesis.py /tmp/design.json [--fixed-eps] [--only I,II,III]

It reads the plant (physical, row-major), the scaling and the search settings from the JSON the
example prints, builds Controllers I (§B.2), II (§C.2) and III (§D.4, h1 = 0) in cvxpy with γ² and
ε as parameters (one DPP compilation per controller, then re-solves), runs the same
margin-maximisation bisection and ε search as `dpcs_lmi::synth::synthesise`, and prints, per
controller, γ, K, the number of solves and the wall time, next to the Rust values from the JSON.
With --fixed-eps the ε search is skipped and the Rust ε is used (γ search only).
"""
import json
import math
import sys
import time

import cvxpy as cp
import numpy as np


def he(m):
    return m + m.T


class Search:
    def __init__(self, plant, design, kind, delay):
        sc = design["scaling"]
        t = np.diag(sc["state"])
        tinv = np.diag(1.0 / np.array(sc["state"]))
        t0, su, sw = sc["time"], sc["input"], sc["disturbance"]
        self.t, self.tinv, self.su, self.sw, self.t0 = t, tinv, su, sw, t0
        self.A = [tinv @ np.array(a) @ t * t0 for a in plant["A"]]
        self.B1 = [tinv @ np.array(b) * (t0 * sw) for b in plant["B1"]]
        self.C1 = [np.array(c) @ t for c in plant["C1"]]
        self.B2 = tinv @ np.array(plant["B2"]) * (t0 * su)
        self.D11 = np.array(plant["D11"]) * sw
        self.D12 = np.array(plant["D12"]) * su
        self.u_max = plant["u_max_N"] / su
        self.rho = plant["rho"]
        self.d = design
        self.kind = kind
        self.h1, self.h2 = delay[0] / t0, delay[1] / t0
        self.solves = 0
        self.build()

    def build(self):
        n = self.A[0].shape[0]
        nu, nw, nz = self.B2.shape[1], self.D11.shape[1], self.D11.shape[0]
        d = self.d
        self.g2 = cp.Parameter(nonneg=True, name="gamma2")
        self.eps = cp.Parameter(nonneg=True, name="eps")
        tmar = cp.Variable(name="t")
        dpos = d["delta_pos"]
        In, Iw, Iz = np.eye(n), np.eye(nw), np.eye(nz)
        cons, self.lmis = [], []  # lmis: (expression F with F ⪯ 0 required, strict?)
        Y = cp.Variable((nu, n), name="Y")

        def strict(f):
            fs = (f + f.T) / 2
            cons.append(fs + tmar * np.eye(f.shape[0]) << 0)
            self.lmis.append((fs, True))

        def nonstrict(f):
            fs = (f + f.T) / 2
            cons.append(fs << 0)
            self.lmis.append((fs, False))

        z = lambda r, c: np.zeros((r, c))
        if self.kind == "I":
            X = cp.Variable((n, n), symmetric=True, name="X")
            lyap = X
            for a, b1, c1 in zip(self.A, self.B1, self.C1):
                strict(cp.bmat([
                    [he(a @ X + self.B2 @ Y), b1, X @ c1.T + Y.T @ self.D12.T],
                    [b1.T, -self.g2 * Iw, self.D11.T],
                    [c1 @ X + self.D12 @ Y, self.D11, -Iz]]))
            nonstrict(-(X - dpos * In))
        elif self.kind == "II":
            h = self.h2
            X = cp.Variable((n, n), name="X")
            P = cp.Variable((n, n), symmetric=True)
            Q = cp.Variable((n, n), symmetric=True)
            R = cp.Variable((n, n), symmetric=True)
            lyap = P
            b2y = self.B2 @ Y
            for a, b1, c1 in zip(self.A, self.B1, self.C1):
                o11 = he(a @ X) + Q - R
                o12 = P - X + self.eps * (X.T @ a.T)
                o13 = b2y + R
                o15 = X.T @ c1.T
                o22 = -self.eps * he(X) + h * h * R
                o23 = self.eps * b2y
                o24 = self.eps * b1
                o35 = Y.T @ self.D12.T
                strict(cp.bmat([
                    [o11, o12, o13, b1, o15],
                    [o12.T, o22, o23, o24, z(n, nz)],
                    [o13.T, o23.T, -(Q + R), z(n, nw), o35],
                    [b1.T, o24.T, z(nw, n), -self.g2 * Iw, self.D11.T],
                    [o15.T, z(nz, n), o35.T, self.D11, -Iz]]))
            for m in (P, Q, R):
                nonstrict(-(m - dpos * In))
        else:
            assert self.h1 == 0.0, "the peer implements the [0, h] form only"
            h = self.h2
            X = cp.Variable((n, n), name="X")
            P = cp.Variable((n, n), symmetric=True)
            S = cp.Variable((n, n), symmetric=True)
            R = cp.Variable((n, n), symmetric=True)
            S12 = cp.Variable((n, n))
            lyap = P
            b2y = self.B2 @ Y
            for a, b1, c1 in zip(self.A, self.B1, self.C1):
                f11 = he(a @ X) + S - R
                f12 = P - X + self.eps * (X.T @ a.T)
                f14 = b2y + R - S12
                f16 = X.T @ c1.T
                f22 = -self.eps * he(X) + h * h * R
                f24 = self.eps * b2y
                f25 = self.eps * b1
                f34 = R - S12.T
                f44 = -2 * R + he(S12)
                f46 = Y.T @ self.D12.T
                strict(cp.bmat([
                    [f11, f12, S12, f14, b1, f16],
                    [f12.T, f22, z(n, n), f24, f25, z(n, nz)],
                    [S12.T, z(n, n), -(S + R), f34, z(n, nw), z(n, nz)],
                    [f14.T, f24.T, f34.T, f44, z(n, nw), f46],
                    [b1.T, f25.T, z(nw, n), z(nw, n), -self.g2 * Iw, self.D11.T],
                    [f16.T, z(nz, n), z(nz, n), f46.T, self.D11, -Iz]]))
            nonstrict(-cp.bmat([[R, S12], [S12.T, R]]))
            for m in (P, S, R):
                nonstrict(-(m - dpos * In))
        for i in range(nu):
            nonstrict(cp.bmat([[-np.eye(1), math.sqrt(self.rho) * Y[i:i + 1, :]],
                               [math.sqrt(self.rho) * Y[i:i + 1, :].T, -self.u_max ** 2 * lyap]]))
        cons.append(tmar <= d["margin_cap"])
        self.X, self.Y, self.t = X, Y, tmar
        self.prob = cp.Problem(cp.Maximize(tmar), cons)

    def evaluate(self, gamma_s, eps):
        """'F' with a certificate (γs, ε, Ks, t), 'I' (solved, t ≤ 0) or 'U' (anything else)."""
        self.g2.value = gamma_s * gamma_s
        self.eps.value = eps
        self.solves += 1
        try:
            self.prob.solve(solver=cp.CLARABEL, max_iter=200, tol_gap_abs=1e-8, tol_gap_rel=1e-8, tol_feas=1e-8)
        except cp.error.SolverError:
            return "U", None, None
        if self.prob.status != cp.OPTIMAL:
            return "U", None, None
        t = float(self.t.value)
        if t <= 0:
            return "I", None, t
        tol = self.d["nonstrict_tol"]
        for f, is_strict in self.lmis:
            lam = np.linalg.eigvalsh((f.value + f.value.T) / 2).max()
            if (is_strict and lam >= 0) or (not is_strict and lam > tol):
                return "U", None, None
        ks = np.linalg.solve(self.X.value.T, self.Y.value.T).T
        return "F", (gamma_s, eps, ks, t), t

    def bisect(self, eps, lo, best, infeasible=None):
        """Same bracketing as dpcs_lmi::synth (secant/chord steps on the concave t*(γ²))."""
        tol, cap = self.tol, self.d["margin_cap"]
        lo_g, hi_g = lo * lo, best[0] ** 2
        feas = [(hi_g, best[3])]
        infs = [(infeasible[0] ** 2, infeasible[1])] if infeasible else []
        last_unknown, streak = False, 0

        def root(p1, p2):
            (g1, t1), (g2, t2) = p1, p2
            if t2 == t1 or g2 == g1:
                return None
            r = g1 - t1 * (g2 - g1) / (t2 - t1)
            return r if math.isfinite(r) else None

        while True:
            uncapped = len(feas) >= 2 and feas[1][1] < cap * (1 - 1e-5) and feas[1][1] > feas[0][1]
            if uncapped:
                r = root(feas[0], feas[1])
                if r is not None:
                    lo_g = max(lo_g, r)
            if len(infs) >= 2 and infs[1][1] > infs[0][1]:
                r = root(infs[0], infs[1])
                if r is not None:
                    lo_g = max(lo_g, r)
            if lo_g >= hi_g or math.sqrt(hi_g / lo_g) - 1 <= tol:
                return best
            mid = math.sqrt(lo_g * hi_g)
            capped = bool(feas) and feas[0][1] >= cap * (1 - 1e-5)
            est = None
            if not (capped or last_unknown):
                if streak > 0 and uncapped:
                    est = root(feas[0], feas[1])
                elif infs and feas:
                    (gi, ti), (gf, tf) = infs[-1], feas[0]
                    wi = 0.5 ** (streak - 1) if streak > 1 else 1.0
                    wf = 0.5 ** (-streak - 1) if streak < -1 else 1.0
                    est = root((gi, ti * wi), (gf, tf * wf))
            if est is not None and math.isfinite(est * (1 + tol)):
                trial = min(max(est * (1 + tol), lo_g * (1 + 0.5 * tol)), hi_g / (1 + 0.5 * tol))
            else:
                trial = mid
            v, c, t = self.evaluate(math.sqrt(trial), eps)
            if v == "F":
                hi_g, best = trial, c
                feas = [(trial, c[3])] + feas[:1]
                last_unknown, streak = False, max(streak, 0) + 1
            elif v == "I":
                lo_g = trial
                infs = (infs + [(trial, t)])[-2:]
                last_unknown, streak = False, min(streak, 0) - 1
            else:
                lo_g, last_unknown, streak = trial, True, 0

    def gamma_for_eps(self, eps, below):
        lo = max(self.d["gamma_min"] * self.sw, np.linalg.svd(self.D11, compute_uv=False).max())
        hi = self.d["gamma_max"] * self.sw
        if below is not None:
            top = below / (1 + 2 * self.tol)
            if top <= lo:
                return None
            v, c, _ = self.evaluate(top, eps)
            return self.bisect(eps, lo, c) if v == "F" else None
        rung, last_inf = min(max(10 * lo, 1.0), hi), None
        while True:
            v, c, t = self.evaluate(rung, eps)
            if v == "F":
                return self.bisect(eps, lo, c, last_inf)
            if v == "I":
                lo, last_inf = max(lo, rung), (rung, t)
            if rung >= hi:
                return None
            rung = min(rung * 10, hi)

    def run(self, fixed_eps=None, grid=None, refine=None):
        best = None
        self.tol = self.d["rel_tol"]
        if self.kind == "I":
            best = self.gamma_for_eps(1.0, None)
        elif fixed_eps is not None:
            best = self.gamma_for_eps(fixed_eps, None)
        else:
            grid = grid or self.d["eps_grid"]
            refine = self.d["eps_refine"] if refine is None else refine
            self.tol = max(self.d["search_tol"], self.d["rel_tol"])
            for e in grid:
                c = self.gamma_for_eps(e, best[0] if best else None)
                best = c or best
            if best is not None:
                centre = best[1]
                s = sorted(grid)
                step = min(math.log(b / a) for a, b in zip(s, s[1:])) / 2 if len(s) > 1 else 0.5
                for _ in range(refine):
                    for e in (centre * math.exp(step), centre / math.exp(step)):
                        c = self.gamma_for_eps(e, best[0])
                        if c is not None:
                            best, centre = c, e
                            break
                    step /= 2
                self.tol = self.d["rel_tol"]
                lo = best[0] / (1 + 2 * self.d["search_tol"])
                best = self.bisect(best[1], lo, best)
        if best is None:
            return None
        gamma_s, eps, ks, t = best
        k = self.su * ks @ self.tinv
        return gamma_s / self.sw, eps, k, t


def main():
    path = sys.argv[1]
    fixed = "--fixed-eps" in sys.argv
    only = None
    if "--only" in sys.argv:
        only = sys.argv[sys.argv.index("--only") + 1].split(",")
    doc = json.load(open(path))
    plant, design = doc["plant"], doc["design"]
    eps_ii = next((c["eps"] for c in doc["controllers"] if c["kind"] == "II"), None)
    for c in doc["controllers"]:
        if only and c["kind"] not in only:
            continue
        t0 = time.perf_counter()
        s = Search(plant, design, c["kind"], c["delay_s"])
        if c["kind"] == "III" and eps_ii is not None:
            # Same seeding as the Rust example: III starts from II's ε, two refinement steps.
            res = s.run(fixed_eps=c["eps"] if fixed else None, grid=[eps_ii], refine=2)
        else:
            res = s.run(fixed_eps=c["eps"] if fixed else None)
        wall = time.perf_counter() - t0
        if res is None:
            print(json.dumps({"kind": c["kind"], "status": "no certificate", "solves": s.solves, "wall_s": wall}))
            continue
        gamma, eps, k, t = res
        out = {
            "kind": c["kind"],
            "gamma_cvxpy": gamma,
            "gamma_rust": c["gamma"],
            "gamma_rel_diff": abs(gamma - c["gamma"]) / c["gamma"] if c["gamma"] else None,
            "eps_cvxpy": eps if c["kind"] != "I" else None,
            "eps_rust": c["eps"],
            "K_cvxpy": k.tolist(),
            "margin": t,
            "solves": s.solves,
            "wall_s": wall,
            "mode": "fixed eps" if fixed else "full search",
        }
        print(json.dumps(out))


if __name__ == "__main__":
    main()
