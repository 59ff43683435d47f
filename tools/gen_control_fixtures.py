#!/usr/bin/env python3
"""Reference values for the controller linear algebra (thesis 3.2).

Builds the augmented hover model of thesis eq. 3.2/3.3 from the Table 3.1
constants *independently of the Rust code*, and for log-spaced sampling periods
in [1 ms, 1 s] (plus the 20 ms and 30 ms used in the thesis experiments) writes:

  Phi, Gamma  exact ZOH, scipy.linalg.expm([[A, B], [0, 0]] T)
  Brd         ZOH of the reference input B_p,r = [0_{12x3}; -I_3],
              expm([[A, B_p,r], [0, 0]] T)
  P           scipy.linalg.solve_discrete_are(Phi, Gamma, Q, R)
  K           (R + Gamma' P Gamma)^-1 Gamma' P Phi (a linear solve)
  radius      spectral radius of Phi - Gamma K (numpy eigenvalues)
  h2          sqrt(trace(W)), W = solve_discrete_lyapunov(Acl, Brd Brd')
              (MATLAB norm(sys, 2) of x+ = Acl x + Brd w, y = x)
  gain_norm   largest singular value of K
  residual    SciPy's own relative DARE residual ||rhs(P) - P||_F / ||P||_F

and, to test the matrix exponential on dense non-normal matrices on every
Pade branch, expm of one fixed pseudo-random 6x6 matrix (numpy default_rng,
seed 2017, scaled to 1-norms from 0.01 to 60).

into tests/fixtures/control/dlqr_reference.json (floats via repr: full double
precision).

Run from the repository root:

    python3 -m venv /work/wt/.venv        # once
    /work/wt/.venv/bin/pip install -r tools/requirements-fixtures.txt
    /work/wt/.venv/bin/python tools/gen_control_fixtures.py
"""

import json
import os
import sys

import numpy as np
import scipy
import scipy.linalg as sla

# Thesis Table 3.1 (AscTec Hummingbird).
G = 9.80665  # m/s^2
M = 0.515  # kg
DX, DY, DZ = 0.0075, 0.0075, 0.015  # kg/s
IXX, IYY, IZZ = 0.0040, 0.0040, 0.0044  # kg m^2
# LQR weights, Table 3.1: Q = 10 diag(q), R = 2 I4.
QDIAG = 10.0 * np.array([100, 100, 100, 100, 100, 100, 10, 10, 10, 1, 1, 1, 50, 50, 50], float)
RDIAG = np.array([2.0, 2.0, 2.0, 2.0])

# State order (x, y, z, phi, theta, psi, xd, yd, zd, phid, thetad, psid, xI, yI, zI);
# input order (tau_phi, tau_theta, tau_psi, N).
X, Y, Z, PHI, THETA, PSI, XD, YD, ZD, PHID, THETAD, PSID, XI, YI, ZI = range(15)
TAU_PHI, TAU_THETA, TAU_PSI, THRUST = range(4)


def augmented_model():
    """A_aug (15x15), B_aug (15x4), B_r (15x3) of thesis eq. 3.2/3.3."""
    a = np.zeros((15, 15))
    b = np.zeros((15, 4))
    # kinematics: position and angle derivatives are the rate states
    for pos, vel in [(X, XD), (Y, YD), (Z, ZD), (PHI, PHID), (THETA, THETAD), (PSI, PSID)]:
        a[pos, vel] = 1.0
    # xddot = g theta - Dx/m xdot ; yddot = -g phi - Dy/m ydot ; zddot = N/m - Dz/m zdot
    a[XD, THETA] = G
    a[XD, XD] = -DX / M
    a[YD, PHI] = -G
    a[YD, YD] = -DY / M
    a[ZD, ZD] = -DZ / M
    b[ZD, THRUST] = 1.0 / M
    # phiddot = tau_phi / Ixx, thetaddot = tau_theta / Iyy, psiddot = tau_psi / Izz
    b[PHID, TAU_PHI] = 1.0 / IXX
    b[THETAD, TAU_THETA] = 1.0 / IYY
    b[PSID, TAU_PSI] = 1.0 / IZZ
    # integrators: xdot_I = x - x_ref, ...
    a[XI, X] = a[YI, Y] = a[ZI, Z] = 1.0
    br = np.zeros((15, 3))
    br[XI, 0] = br[YI, 1] = br[ZI, 2] = -1.0
    return a, b, br


def zoh(a, b, t):
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a * t
    blk[:n, n:] = b * t
    e = sla.expm(blk)
    return e[:n, :n], e[:n, n:]


def rel_residual(phi, gam, q, r, p):
    s = r + gam.T @ p @ gam
    k = np.linalg.solve(s, gam.T @ p @ phi)
    acl = phi - gam @ k
    rhs = acl.T @ p @ acl + k.T @ r @ k + q
    return np.linalg.norm(rhs - p) / np.linalg.norm(p)


def mat(m):
    return [[float(v) for v in row] for row in np.asarray(m)]


def main():
    a, b, br = augmented_model()
    q = np.diag(QDIAG)
    r = np.diag(RDIAG)
    periods = sorted(set(np.logspace(-3.0, 0.0, 13).tolist() + [0.02, 0.03]))
    cases = []
    for t in periods:
        phi, gam = zoh(a, b, t)
        _, brd = zoh(a, br, t)
        p = sla.solve_discrete_are(phi, gam, q, r)
        p = 0.5 * (p + p.T)
        k = np.linalg.solve(r + gam.T @ p @ gam, gam.T @ p @ phi)
        acl = phi - gam @ k
        radius = float(np.max(np.abs(np.linalg.eigvals(acl))))
        w = sla.solve_discrete_lyapunov(acl, brd @ brd.T)
        h2 = float(np.sqrt(np.trace(w)))
        cases.append(
            {
                "period": float(t),
                "phi": mat(phi),
                "gamma": mat(gam),
                "brd": mat(brd),
                "p": mat(p),
                "k": mat(k),
                "radius": radius,
                "h2": h2,
                "gain_norm": float(np.linalg.norm(k, 2)),
                "residual": float(rel_residual(phi, gam, q, r, p)),
            }
        )
        print(f"T {t:.5f}  radius {radius:.6f}  h2 {h2:.6e}  ||K|| {cases[-1]['gain_norm']:.6e}"
              f"  residual {cases[-1]['residual']:.2e}")
    rng = np.random.default_rng(2017)
    m0 = rng.standard_normal((6, 6))
    m0 /= np.linalg.norm(m0, 1)
    expm_cases = []
    for scale in [0.01, 0.2, 0.9, 2.0, 5.0, 60.0]:
        m = m0 * scale
        expm_cases.append({"norm1": float(scale), "m": mat(m), "e": mat(sla.expm(m))})
    out = {
        "generator": "tools/gen_control_fixtures.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": sys.version.split()[0],
        "a_aug": mat(a),
        "b_aug": mat(b),
        "q": mat(q),
        "r": mat(r),
        "cases": cases,
        "expm_cases": expm_cases,
    }
    path = os.path.join("tests", "fixtures", "control", "dlqr_reference.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(out, f, indent=None, separators=(",", ":"))
        f.write("\n")
    print(f"wrote {path} ({os.path.getsize(path)} bytes)")


if __name__ == "__main__":
    main()
