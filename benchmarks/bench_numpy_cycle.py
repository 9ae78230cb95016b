"""Why the ball engine is compiled: one BALL cycle written in plain vectorised numpy.

    python benchmarks/bench_numpy_cycle.py

Times the same cycle as crushbed.engines.ball.step.advance (disc-disc and disc-wall
force-displacement with series stiffness, shear springs, Coulomb slip, dashpots, then the law of
motion with global damping and the velocity cap) on the standard bed jammed at 20,000 cycles,
with a fixed pair list (no neighbour rebuilds, which only flatters numpy), and prints it beside
the compiled kernel's time per cycle on the same state. Both integrate BALL's explicit contact
dashpots (engine option implicit_dashpots = false; the default implicit ones cost about 1.6
times as much per cycle in a dense bed: benchmarks/bench_ball.py, section 3). Prints figures;
asserts nothing.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from crushbed.model import Breakage
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation


def numpy_cycle(s: dict, h: float) -> None:
    """One cycle on arrays in `s`, in place (the same physics as the kernel)."""
    x, v, w, r, m, inertia = s["x"], s["v"], s["w"], s["r"], s["m"], s["I"]
    i, j = s["pi"], s["pj"]
    d = x[j] - x[i]
    dist = np.hypot(d[:, 0], d[:, 1])
    ov = r[i] + r[j] - dist
    live = ov > 0
    n = d / dist[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    rv = v[j] - v[i]
    vn = np.einsum("ij,ij->i", rv, n)
    vt = np.einsum("ij,ij->i", rv, t) - w[i] * r[i] - w[j] * r[j]
    kn = s["k"] / 2
    mstar = m[i] * m[j] / (m[i] + m[j])
    fn = np.where(live, kn * ov, 0.0)
    fs = np.where(live, s["fs"] + kn * vt * h, 0.0)
    lim = 0.05 * fn
    slip = np.abs(fs) > lim
    fs = np.where(slip, np.sign(fs) * lim, fs)
    s["fs"] = fs
    c = 2 * 0.5 * np.sqrt(mstar * kn)
    fnt = np.where(live, fn - c * vn, 0.0)
    fst = np.where(live & ~slip, fs + c * vt, fs)
    f = -fnt[:, None] * n + fst[:, None] * t
    force = np.zeros_like(x)
    np.add.at(force, i, f)
    np.add.at(force, j, -f)
    mom = np.zeros_like(w)
    np.add.at(mom, i, fst * r[i])
    np.add.at(mom, j, fst * r[j])
    # four axis-aligned walls of the box: overlap with each
    for axis, pos, sign in ((1, 25.0, 1), (0, 475.0, -1), (1, s["top"], -1), (0, 25.0, 1)):
        ovw = r - sign * (x[:, axis] - pos)
        touch = ovw > 0
        force[touch, axis] += sign * kn * ovw[touch]
    a = 0.5
    v[:] = (v * (1 - a * h / 2) + h * force / m[:, None]) / (1 + a * h / 2)
    w[:] = (w * (1 - a * h / 2) + h * mom / inertia) / (1 + a * h / 2)
    np.clip(v, -5.0, 5.0, out=v)
    x += h * v


def main() -> None:
    scene = load_scene("standard", {"engine.ball.implicit_dashpots": False})
    scene.breakage = Breakage(enabled=False)
    sim = Simulation(scene).run(20000)
    eng = sim.engine
    st = eng.get_state()
    d = eng.discs()
    rho = 2000.0
    m = np.pi * d["r"] ** 2 * rho
    s = {"x": d["x"].copy(), "v": d["v"].copy(), "w": d["w"].copy(), "r": d["r"], "m": m,
         "I": 0.5 * m * d["r"] ** 2, "pi": st["pi"], "pj": st["pj"], "fs": st["pfs"].copy(),
         "k": 1.5e9, "top": float(eng.wall_segments()[2][0][1])}
    cycles = 2000
    numpy_times, kernel_times = [], []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(cycles):
            numpy_cycle(s, eng.dt)
        numpy_times.append((time.perf_counter() - t) / cycles)
        eng.set_state(st)
        t = time.perf_counter()
        eng.step(cycles)
        kernel_times.append((time.perf_counter() - t) / cycles)
        eng.set_state(st)
    nq, kq = statistics.median(numpy_times), statistics.median(kernel_times)
    print(f"standard bed jammed at 20K cycles: {eng.n} discs, {len(st['pi'])} listed pairs")
    print(f"  vectorised numpy : {nq * 1e6:8.1f} us/cycle -> 23,000 cycles in {nq * 23000:.2f} s")
    print(f"  compiled kernel  : {kq * 1e6:8.1f} us/cycle -> 23,000 cycles in {kq * 23000:.2f} s")
    print(f"  ratio            : {nq / kq:8.1f} x")


if __name__ == "__main__":
    main()
