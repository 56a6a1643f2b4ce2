"""How far friction alone lets a console sink in the D = 2.0 shake: a point mass m held by a friction force
bounded at 15 N (2 x mu x F_grip), the hand moving y = A sin(w t) (A = 3 cm, peak 2 m/s) for 1 s, gravity
along -z. Rigid Coulomb friction (stick if the impulse that stops the slip fits in the bound) against an
elasto-plastic stick spring of wgripper's pair stiffness.  python coulomb_bound.py"""
import numpy as np
A, d, g = 0.03, 2.0, 9.81
w = d / A
def run(m, F, model, kt=16e3, dt=1e-5, T=1.0, ct=0.0):
    v = np.zeros(2); x = np.zeros(2); s = np.zeros(2)   # object rel. pos/vel in world (y,z); spring stretch
    n = int(T / dt)
    for i in range(n):
        t = (i + 1) * dt
        vh = np.array([A * w * np.cos(w * t), 0.0]); xh = np.array([A * np.sin(w * t), 0.0])
        vs = v + dt * np.array([0.0, -g])        # free velocity
        if model == "coulomb":
            rel = vs - vh
            need = m * np.linalg.norm(rel)
            if need <= F * dt:
                v = vh.copy()
            else:
                v = vs - (F * dt / m) * rel / np.linalg.norm(rel)
        else:  # elastoplastic spring, explicit force, semi-implicit update
            rel = v - vh
            s = s + rel * dt
            f = -kt * s - ct * rel
            if np.linalg.norm(f) > F:
                f = f * F / np.linalg.norm(f); s = -f / kt
            v = vs + dt * f / m
        x = x + v * dt
    return x[1] * 1e3
for m in (0.1, 0.23, 0.4):
    print(m, "coulomb dz mm", round(run(m, 15.0, "coulomb"), 1), "spring kt 16e3 N/m", round(run(m, 15.0, "spring"), 1), "spring kt 8e4 N/m", round(run(m, 15.0, "spring", kt=8e4), 1))
