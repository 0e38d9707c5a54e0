#!/usr/bin/env python3
"""Cross-check flight-sim against MuJoCo (not part of the test run).

1. Trajectory: the same free-floating 22-hinge tree (assets/creatures/hinge22.json), and the
   dragon (ball, universal and hinge joints), from the same random initial velocities, gravity
   on, no servos/air/contacts, 1 s at dt = 0.001; both engines with RK4 and both with their
   semi-implicit Euler. Reports the largest joint-angle / orientation and base-position
   difference over the second against a stated tolerance.
2. Speed: µs/step of `choreo bench flight` (PD servos holding the zero pose; with and without
   per-polygon aerodynamics) and of MuJoCo (`mj_step(nstep=N)`, Euler, joint springs/dampers
   with the same gains as PD; plain and with its ellipsoid fluid model at density 1.275), one
   core, same run.

Usage: pip install mujoco; cargo build --release -p cli;
       python3 bench/compare_mujoco.py [--choreo target/release/choreo] [--steps 20000]
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

try:
    import mujoco
except ImportError:
    sys.exit("pip install mujoco")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CREATURES = os.path.join(ROOT, "assets", "creatures")


def shape_inertia(shape, m):
    if "box" in shape:
        x, y, z = shape["box"]
        return [m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12]
    c = shape["capsule"]
    r, l, axis = c["radius"], c["length"], "xyz".index(c["axis"])
    vc, vs = math.pi * r * r * l, 4 / 3 * math.pi * r ** 3
    mc, ms = m * vc / (vc + vs), m * vs / (vc + vs)
    axial = mc * r * r / 2 + ms * 2 * r * r / 5
    off = l / 2 + 3 * r / 8
    trans = mc * (l * l / 12 + r * r / 4) + ms * (2 * r * r / 5 + off * off - (3 * r / 8) ** 2)
    d = [trans] * 3
    d[axis] = axial
    return d


def geom_for(shape, com):
    p = " ".join(map(str, com))
    if "box" in shape:
        h = " ".join(str(s / 2) for s in shape["box"])
        return f'<geom type="box" size="{h}" pos="{p}" contype="0" conaffinity="0" mass="0"/>'
    c = shape["capsule"]
    axis = {"x": "0 1 0 90", "y": "1 0 0 90", "z": "1 0 0 0"}[c["axis"]]
    return (f'<geom type="capsule" size="{c["radius"]} {c["length"] / 2}" pos="{p}" '
            f'axisangle="{axis}" contype="0" conaffinity="0" mass="0"/>')


def to_mjcf(creature, integrator="Euler", fluid=False, springs=True):
    """MJCF of a flight-sim creature: same tree order (depth-first, file order), bodies at
    their joints, inertia at the centre of mass; universal = two hinges in joint order."""
    bodies = creature["bodies"]
    children = {}
    roots = []
    for b in bodies:
        (children.setdefault(b["parent"], []) if b.get("parent") else roots).append(b)

    def joint_xml(b):
        j = b["joint"]
        kp = j.get("kp", 0.0) if springs else 0.0
        kd = j.get("kd", 2 * math.sqrt(kp)) if springs else 0.0
        extra = f'stiffness="{kp}" damping="{kd}"' if kp > 0 else ""
        t = j["type"]
        if t == "free":
            return "<freejoint/>"
        if t == "fixed":
            return ""
        if t == "ball":
            return f'<joint type="ball" name="{b["name"]}" {extra}/>'
        if t in ("revolute", "hinge"):
            a = " ".join(map(str, j["axis"]))
            return f'<joint type="hinge" name="{b["name"]}" axis="{a}" {extra}/>'
        if t == "universal":
            return "".join(f'<joint type="hinge" name="{b["name"]}_{k}" axis="{" ".join(map(str, ax))}" {extra}/>'
                           for k, ax in enumerate(j["axes"]))
        raise ValueError(t)

    def body_xml(b):
        com = b.get("com", [0, 0, 0])
        inertia = b.get("inertia") or shape_inertia(b["shape"], b["mass"])
        pos = " ".join(map(str, b.get("offset", [0, 0, 0])))
        fl = ' fluidshape="ellipsoid"' if fluid else ""
        g = geom_for(b["shape"], com).replace("/>", f"{fl}/>") if "shape" in b else ""
        inner = "".join(body_xml(c) for c in children.get(b["name"], []))
        return (f'<body name="{b["name"]}" pos="{pos}">{joint_xml(b)}'
                f'<inertial pos="{" ".join(map(str, com))}" mass="{b["mass"]}" '
                f'diaginertia="{" ".join(map(str, inertia))}"/>{g}{inner}</body>')

    density = 'density="1.275" viscosity="0"' if fluid else ""
    return (f'<mujoco><compiler inertiafromgeom="false" angle="radian"/>'
            f'<option timestep="0.001" gravity="0 -9.81 0" integrator="{integrator}" {density}>'
            f'<flag contact="disable"/></option>'
            f'<worldbody>{"".join(body_xml(b) for b in roots)}</worldbody></mujoco>')


def run_choreo(choreo, args):
    out = subprocess.run([choreo] + args, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def quat_angle(a, b):
    """Angle of conj(a)·b, accurate for tiny angles."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return 2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def trajectory_check(choreo, integrator, name="hinge22", seconds=1.0, seed=1, perturb=0.5):
    path = os.path.join(CREATURES, f"{name}.json")
    creature = json.load(open(path))
    with tempfile.TemporaryDirectory() as tmp:
        run_choreo(choreo, ["flight", "simulate", "--creature", path, "--passive", "--no-aero",
                            "--seconds", str(seconds), "--perturb", str(perturb), "--seed", str(seed),
                            "--integrator", {"RK4": "rk4", "Euler": "euler"}[integrator],
                            "--fps", "1000", "--out", tmp, "--json"])
        data = np.genfromtxt(os.path.join(tmp, "trajectory.csv"), delimiter=",", names=True)
        header = open(os.path.join(tmp, "trajectory.csv")).readline().strip().split(",")
    cols = np.array([list(r) for r in data])
    nq = sum(1 for h in header if h.startswith("q."))
    nv = sum(1 for h in header if h.startswith("v."))
    q0, v0 = cols[0, 1:1 + nq], cols[0, 1 + nq:1 + nq + nv]
    model = mujoco.MjModel.from_xml_string(to_mjcf(creature, integrator, springs=False))
    assert model.nq == nq and model.nv == nv, (model.nq, nq, model.nv, nv)
    d = mujoco.MjData(model)
    d.qpos[:] = q0
    # flight-sim free velocity: (ω_body, v_body); MuJoCo: (v_world, ω_body).
    qw, qx, qy, qz = q0[3:7]
    r = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                  [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                  [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
    d.qvel[:] = v0
    d.qvel[0:3] = r @ v0[3:6]
    d.qvel[3:6] = v0[0:3]
    # Which q entries are quaternions (free base orientation, ball joints).
    quats = [3]
    for j in range(1, model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            quats.append(int(model.jnt_qposadr[j]))
    in_quat = set(i for a in quats for i in range(a, a + 4))
    angles = [i for i in range(7, nq) if i not in in_quat]
    worst_angle, worst_pos = 0.0, 0.0
    times = cols[:, 0]
    for k in range(1, len(times)):
        mujoco.mj_step(model, d)
        ours = cols[k, 1:1 + nq]
        worst_pos = max(worst_pos, float(np.abs(ours[0:3] - d.qpos[0:3]).max()))
        # Orientation differences as angles; hinge angles directly.
        for a in quats:
            worst_angle = max(worst_angle, quat_angle(ours[a:a + 4], d.qpos[a:a + 4]))
        if angles:
            worst_angle = max(worst_angle, float(np.abs(ours[angles] - d.qpos[angles]).max()))
    return worst_angle, worst_pos, len(times) - 1


def time_mujoco(creature, fluid, steps, repeats):
    model = mujoco.MjModel.from_xml_string(to_mjcf(creature, "Euler", fluid=fluid))
    d = mujoco.MjData(model)
    mujoco.mj_step(model, d, nstep=steps // 10)
    out = []
    for _ in range(repeats):
        mujoco.mj_resetData(model, d)
        t = time.perf_counter()
        mujoco.mj_step(model, d, nstep=steps)
        out.append((time.perf_counter() - t) * 1e6 / steps)
    return sorted(out)[len(out) // 2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--choreo", default=os.path.join(ROOT, "target", "release", "choreo"))
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    print(f"MuJoCo {mujoco.__version__}; choreo {a.choreo}")
    print("\n## trajectory cross-check, 1 s, same initial state (perturb 0.5 rad/s, seed 1)")
    # Stated tolerances: both RK4 solutions agree to 1e-9; the two semi-implicit Euler schemes
    # differ at O(dt) (flight-sim balances the base momentum, MuJoCo does not) within 5e-3.
    failed = False
    for name in ("hinge22", "dragon"):
        for integ, tol in (("RK4", 1e-9), ("Euler", 5e-3)):
            ang, pos, n = trajectory_check(a.choreo, integ, name)
            ok = ang < tol and pos < tol
            failed |= not ok
            print(f"| {name} | {integ} vs {integ} | {n} steps | max angle diff {ang:.2e} rad | "
                  f"max base position diff {pos:.2e} m | tolerance {tol:g} | {'ok' if ok else 'FAIL'} |")
    print("\n## µs/step, one core, dt = 0.001, PD/joint springs holding the zero pose")
    print("| model | DoF | flight-sim | flight-sim + per-polygon aero | MuJoCo plain | MuJoCo + ellipsoid fluid |")
    print("|---|---|---|---|---|---|")
    for name in ("hinge22", "dragon", "worm"):
        path = os.path.join(CREATURES, f"{name}.json")
        creature = json.load(open(path))
        base = ["bench", "flight", "--creature", path, "--steps", str(a.steps), "--repeats", str(a.repeats), "--json"]
        plain = run_choreo(a.choreo, base + ["--no-aero"])
        aero = run_choreo(a.choreo, base)
        mj_plain = time_mujoco(creature, False, a.steps, a.repeats)
        mj_fluid = time_mujoco(creature, True, a.steps, a.repeats)
        print(f"| {name} ({aero['shells']} shells) | {aero['dof']} | {plain['us_per_step']:.2f} | "
              f"{aero['us_per_step']:.2f} | {mj_plain:.2f} | {mj_fluid:.2f} |")
    if failed:
        sys.exit("trajectory cross-check outside its tolerance")


if __name__ == "__main__":
    main()
