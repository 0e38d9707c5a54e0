#!/usr/bin/env python3
"""Writes the creature and keyframe JSON files of this folder (schema: README.md).

The creature dimensions, masses, DoF counts and PD gains follow thesis Table 5.1 and §5.2.1 /
§5.3.4; the segment layout inside those envelopes is ours. Run from anywhere:
    python3 assets/creatures/make_creatures.py
"""
import json
import math
import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))


def box(name, parent, joint, offset, mass, com, size, shells=None):
    b = {"name": name, "joint": joint, "offset": offset, "mass": mass, "com": com,
         "shape": {"box": size}}
    if parent is not None:
        b["parent"] = parent
    if shells:
        b["shells"] = shells
    return b


def capsule(name, parent, joint, offset, mass, com, radius, length, axis, shells=None):
    b = box(name, parent, joint, offset, mass, com, [1, 1, 1], shells)
    b["shape"] = {"capsule": {"radius": radius, "length": length, "axis": axis}}
    return b


def servo(kind, kp, limit, kd_ratio=0.05, **extra):
    j = {"type": kind, "kp": kp, "kd": r6(kd_ratio * kp), "torque_limit": limit}
    j.update(extra)
    return j


def quad(name, x0, x1, z0, z1, y=0.0, x0b=None, x1b=None):
    """Membrane quad in the body's xz plane from span z0 to z1; chord x0..x1 at z0 and
    x0b..x1b at z1 (tapering)."""
    x0b = x0 if x0b is None else x0b
    x1b = x1 if x1b is None else x1b
    return {"name": name, "vertices": [[x0, y, z0], [x1, y, z0], [x1b, y, z1], [x0b, y, z1]]}


def write(name, data):
    text = json.dumps(data, indent=1)
    # Keep numeric vectors on one line.
    text = re.sub(r"\[\s+([-\d.e,\s]+?)\s+\]",
                  lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]", text)
    with open(os.path.join(HERE, name), "w") as f:
        f.write(text + "\n")


# ---------------------------------------------------------------- quaternion helpers
def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw]


def qaxis(axis, angle):
    s = math.sin(angle / 2)
    return [math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s]


def rotvec(q):
    w, x, y, z = q
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        return [0.0, 0.0, 0.0]
    ang = 2 * math.atan2(n, w)
    return [round(ang * x / n, 6), round(ang * y / n, 6), round(ang * z / n, 6)]


def ball(flap, sweep, twist):
    """Rotation vector of flap about x, then sweep about y, then twist about z."""
    q = qmul(qmul(qaxis([1, 0, 0], flap), qaxis([0, 1, 0], sweep)), qaxis([0, 0, 1], twist))
    return rotvec(q)


def r6(x):
    return round(x, 6)


# ---------------------------------------------------------------- dragon
def dragon(mass_scale=1.0):
    """The dragon; `mass_scale` scales every segment's mass (the thesis flew it at 25-104 kg)."""
    wing, body = 1e5, 5e4
    b = [box("trunk2", None, {"type": "free"}, [0, 20, 0], 22, [0, 0, 0], [0.8, 0.6, 0.5])]
    b.append(box("trunk1", "trunk2", servo("universal", body, 3000, axes=[[0, 0, 1], [0, 1, 0]]),
                 [0.4, 0, 0], 18, [0.4, 0, 0], [0.8, 0.5, 0.45]))
    b.append(box("trunk0", "trunk1", servo("universal", body, 3000, axes=[[0, 0, 1], [0, 1, 0]]),
                 [0.8, 0, 0], 14, [0.4, 0, 0], [0.8, 0.4, 0.35]))
    b.append(box("trunk3", "trunk2", servo("universal", body, 3000, axes=[[0, 0, 1], [0, 1, 0]]),
                 [-0.4, 0, 0], 18, [-0.4, 0, 0], [0.8, 0.5, 0.45]))
    b.append(box("trunk4", "trunk3", servo("universal", body, 3000, axes=[[0, 0, 1], [0, 1, 0]]),
                 [-0.8, 0, 0], 12, [-0.4, 0, 0], [0.8, 0.4, 0.35]))
    b.append(box("tail_wing", "trunk4", servo("universal", wing, 800, axes=[[0, 0, 1], [1, 0, 0]]),
                 [-0.8, 0, 0], 2, [-0.5, 0, 0], [1.0, 0.05, 1.2],
                 [quad("tail_r", 0.0, -1.0, 0.0, 0.6), quad("tail_l", 0.0, -1.0, 0.0, -0.6)]))
    for side, s in (("r", 1), ("l", -1)):
        b.append(box(f"humerus_{side}", "trunk2", servo("ball", wing, 8000), [0.4, 0.1, s * 0.25], 4,
                     [0, 0, s * 0.95], [0.3, 0.1, 1.9],
                     [quad(f"humerus_{side}_in", 0.3, -1.1, 0.0, s * 0.95),
                      quad(f"humerus_{side}_out", 0.3, -1.1, s * 0.95, s * 1.9)]))
        b.append(box(f"forearm_{side}", f"humerus_{side}",
                     servo("universal", wing, 5000, axes=[[0, 1, 0], [0, 0, 1]]),
                     [0, 0, s * 1.9], 3, [0, 0, s * 0.75], [0.25, 0.08, 1.5],
                     [quad(f"forearm_{side}_in", 0.3, -1.1, 0.0, s * 0.75, x1b=-1.0),
                      quad(f"forearm_{side}_out", 0.3, -1.0, s * 0.75, s * 1.5, x0b=0.2, x1b=-0.9)]))
        b.append(box(f"hand_{side}", f"forearm_{side}",
                     servo("revolute", wing, 2500, axis=[1, 0, 0], lower=[-1.2], upper=[1.2]),
                     [0, 0, s * 1.5], 2, [0, 0, s * 0.45], [0.2, 0.06, 0.9],
                     [quad(f"hand_{side}_in", 0.2, -0.9, 0.0, s * 0.45, x0b=0.15, x1b=-0.7),
                      quad(f"hand_{side}_out", 0.15, -0.7, s * 0.45, s * 0.9, x0b=0.1, x1b=-0.3)]))
    if mass_scale != 1.0:
        for body_ in b:
            body_["mass"] = r6(body_["mass"] * mass_scale)
    return {"name": "dragon", "description": "Thesis dragon (Table 5.1, Fig. 5.11): five trunk "
            "segments, two side wings, a tail wing; 22 actuated DoF, 104 kg, 5.0 x 9.1 x 0.6 m.",
            "bodies": b}


def dragon_light():
    """The thesis' light dragon (§5.3.4: 25 kg, energetic wingbeats, rapid maneuvers): the same
    body with every mass scaled by 25/104."""
    c = dragon(25.0 / 104.0)
    c["name"] = "dragon_light"
    c["description"] = ("Thesis light dragon (section 5.3.4): the dragon's body and wings with every "
                        "mass scaled by 25/104; 22 actuated DoF, 25 kg, 5.0 x 9.1 x 0.6 m.")
    return c


def wing_pose(flap, side_sign, sweep=0.0, twist=0.0):
    # Positive flap raises the wing on both sides (mirror the x rotation for the +z side).
    return ball(-side_sign * flap, side_sign * sweep, twist)


def dragon_keys(trim=None):
    # Wing twist about the span (ball-joint twist): the incidence on average, the pronation less
    # (leading edge down) on the downstroke and more on the upstroke, so that the downstroke's
    # lift tilts forward (thrust) and the upstroke meets the air edge-on instead of pulling the
    # dragon down and back. The tail wing is held at the tail trim (trailing edge down) so that its
    # lift balances the nose-up pitching moment of the flapping wings. Without the twist the
    # keyframes give no thrust and the dragon, started at cruise speed, stalls and falls.
    incidence, pronation, tail_trim = trim or DRAGON_TRIM

    def pose(flap, elbow, wrist, tail=0.0, sweep=0.0, neck=0.0, twist=0.0):
        p = {"tail_wing": [r6(tail), 0.0], "trunk0": [r6(neck), 0.0]}
        for side, s in (("r", 1), ("l", -1)):
            p[f"humerus_{side}"] = wing_pose(flap, s, sweep, twist)
            p[f"forearm_{side}"] = [r6(s * elbow), 0.0]
            p[f"hand_{side}"] = [r6(-s * wrist)]
        return p

    def flapping(amp, elbow, n=4):
        poses = []
        for k in range(n):
            ph = 2 * math.pi * k / n
            poses.append(pose(amp * math.cos(ph), elbow * max(0.0, math.sin(ph)),
                              0.5 * amp * math.cos(ph + 0.5),
                              tail=tail_trim + 0.1 * math.sin(ph),
                              twist=incidence - pronation * math.sin(ph)))
        return poses

    return {
        "energetic": flapping(0.9, 0.4),
        "gentle": flapping(0.4, 0.15),
        "glide": [pose(0.1, 0.0, 0.0, tail=tail_trim, twist=incidence)],
        "dive": [pose(0.2, 0.9, 0.6, sweep=0.9, tail=0.2)],
    }


# Wing twist and tail trim of the dragon keyframes (radians; see dragon_keys), tuned with
# `choreo flight simulate` so that the open-loop energetic wingbeats hold height for ~8 s, and
# the forward speed the flying creatures start with (the animation's initial state s0, m/s).
DRAGON_TRIM = (0.0, 0.2, 0.12)  # incidence, pronation, tail trim
# The light dragon's wings carry four times its weight, so the heavy trim loops it over; with the
# tail at 0.22 the open-loop wingbeats climb ~25 m and level out over 8 s instead.
DRAGON_LIGHT_TRIM = (0.0, 0.2, 0.22)
CRUISE = {"dragon": 12.0, "dragon_light": 12.0, "worm": 12.0}
WORM_PRONATION, WORM_ROW_INCIDENCE, WORM_AMPLITUDE = 0.6, (0.2, 0.0, -0.1), 1.0
# Chord scale of the worm's wing membranes.
WORM_CHORD = 1.5


# ---------------------------------------------------------------- worm
def worm():
    wing, body = 1e5, 2e4
    seg = 5.2 / 6
    masses = [12, 12, 12.2, 12, 12, 12]
    b = [box("seg2", None, {"type": "free"}, [0, 20, 0], masses[2], [0, 0, 0], [seg, 0.4, 0.4])]
    for i, parent, off, com in ((1, "seg2", seg / 2, seg / 2), (0, "seg1", seg, seg / 2),
                                (3, "seg2", -seg / 2, -seg / 2), (4, "seg3", -seg, -seg / 2),
                                (5, "seg4", -seg, -seg / 2)):
        b.append(box(f"seg{i}", parent, servo("universal", body, 2000, axes=[[0, 0, 1], [0, 1, 0]]),
                     [r6(off), 0, 0], masses[i], [r6(com), 0, 0], [r6(seg), 0.38, 0.38]))
    c = WORM_CHORD
    for row, segment in enumerate(("seg1", "seg3", "seg5")):
        for side, s in (("r", 1), ("l", -1)):
            n = f"wing{row}_{side}"
            b.append(box(f"{n}_in", segment, servo("ball", wing, 4000), [0, 0.1, s * 0.2], 2.2,
                         [0, 0, s * 0.7], [0.25, 0.06, 1.4],
                         [quad(f"{n}_in_a", c * 0.35, c * -0.55, 0.0, s * 0.7),
                          quad(f"{n}_in_b", c * 0.35, c * -0.55, s * 0.7, s * 1.4)]))
            b.append(box(f"{n}_out", f"{n}_in",
                         servo("revolute", wing, 2000, axis=[1, 0, 0], lower=[-1.2], upper=[1.2]),
                         [0, 0, s * 1.4], 1.1, [0, 0, s * 0.525], [0.2, 0.05, 1.05],
                         [quad(f"{n}_out_a", c * 0.35, c * -0.55, 0.0, s * 0.525, x1b=c * -0.45),
                          quad(f"{n}_out_b", c * 0.35, c * -0.45, s * 0.525, s * 1.05, x0b=c * 0.2,
                               x1b=c * -0.2)]))
    return {"name": "worm", "description": "Thesis six-winged worm (Table 5.1, Fig. 5.11): six "
            "trunk segments, three rows of wings; 34 actuated DoF, 92 kg, 5.2 x 5.3 x 0.4 m.",
            "bodies": b}


def worm_keys():
    # Wing twist as for the dragon (WORM_PRONATION less incidence on the downstroke, more on
    # the upstroke) plus a per-row incidence WORM_ROW_INCIDENCE: the worm has no tail, so the
    # rows' incidences trim its pitching moment.
    def pose(phases, amp=None, yaw=0.0):
        amp = WORM_AMPLITUDE if amp is None else amp
        p = {}
        for row, ph in enumerate(phases):
            twist = WORM_ROW_INCIDENCE[row] - WORM_PRONATION * math.sin(ph)
            for side, s in (("r", 1), ("l", -1)):
                p[f"wing{row}_{side}_in"] = wing_pose(amp * math.cos(ph), s, twist=twist)
                p[f"wing{row}_{side}_out"] = [r6(-s * 0.4 * amp * math.cos(ph + 0.6))]
        for i in (1, 3, 4, 5):
            p[f"seg{i}"] = [0.0, r6(yaw * (1 if i in (1,) else -1))]
        return p

    n = 4
    sync = [pose([2 * math.pi * k / n] * 3) for k in range(n)]
    alt = [pose([2 * math.pi * k / n + r * math.pi for r in range(3)]) for k in range(n)]
    twist = [pose([2 * math.pi * k / n + r * math.pi / 2 for r in range(3)],
                  yaw=0.25 * math.sin(2 * math.pi * k / n)) for k in range(n)]
    return {"synchronous": sync, "alternating": alt, "twisting": twist}


# ---------------------------------------------------------------- spore
def spore():
    wing = 1e4
    b = [capsule("core", None, {"type": "free"}, [0, 20, 0], 10, [0, 0, 0], 0.4, 1.2, "y")]
    b.append(capsule("stalk", "core", servo("universal", wing, 400, axes=[[1, 0, 0], [0, 0, 1]]),
                     [0, -1.0, 0], 4, [0, -3.3, 0], 0.15, 6.3, "y"))
    # Four wings radiating at the top of the core along +x, -x, +z, -z.
    for name, d in (("px", (1, 0)), ("nx", (-1, 0)), ("pz", (0, 1)), ("nz", (0, -1))):
        # The wing's local frame is the core frame; span along d, chord across it.
        dx, dz = d
        cx, cz = -dz, dx  # chord direction

        def poly(r0, r1, c0, c1):
            return {"vertices": [[r6(dx * r0 + cx * c0), 0, r6(dz * r0 + cz * c0)],
                                 [r6(dx * r0 + cx * c1), 0, r6(dz * r0 + cz * c1)],
                                 [r6(dx * r1 + cx * c1), 0, r6(dz * r1 + cz * c1)],
                                 [r6(dx * r1 + cx * c0), 0, r6(dz * r1 + cz * c0)]]}

        size_in = [1.8 if dx else 1.2, 0.04, 1.2 if dx else 1.8]
        size_out = [1.5 if dx else 1.0, 0.03, 1.0 if dx else 1.5]
        b.append(box(f"wing_{name}_in", "core", servo("ball", wing, 1000),
                     [0.4 * dx, 0.6, 0.4 * dz], 1.5, [0.9 * dx, 0, 0.9 * dz], size_in,
                     [poly(0, 0.9, -0.6, 0.6), poly(0.9, 1.8, -0.6, 0.6)]))
        axis = [dz, 0, -dx] if dz else [0, 0, 1]
        b.append(box(f"wing_{name}_out", f"wing_{name}_in",
                     servo("revolute", wing, 300, axis=[abs(a) for a in axis], lower=[-1.2], upper=[1.2]),
                     [1.8 * dx, 0, 1.8 * dz], 1.0, [0.75 * dx, 0, 0.75 * dz], size_out,
                     [poly(0, 0.75, -0.5, 0.5), poly(0.75, 1.5, -0.4, 0.4)]))
    return {"name": "spore", "description": "Thesis four-winged spore (Table 5.1, Fig. 5.11): a "
            "light core with a long stalk and four wings; 18 actuated DoF, 24 kg, "
            "7.4 x 7.4 x 8.6 m.", "bodies": b}


def spore_keys():
    # Hovering strokes: each wing is flat on the downstroke and turned about its span by
    # SPORE_FEATHER (edge-on) on the upstroke, so that the stroke pair pushes air down; all four
    # turn the same way about their outward span axis, which also spins the spore about the
    # vertical (the screw-like motion of §5.3.4).
    poses = []
    for k in range(4):
        ph = 2 * math.pi * k / 4
        a = SPORE_AMPLITUDE * math.cos(ph)
        # Poses 3 and 0 are the targets of the upstroke (from down through mid to up).
        tw = SPORE_FEATHER if k in (3, 0) else 0.0
        p = {"stalk": [0.0, 0.0]}
        # Raising each wing tip: rotate about the axis perpendicular to its span, then turn the
        # wing about its outward span axis.
        p["wing_px_in"] = rotvec(qmul(qaxis([0, 0, 1], a), qaxis([1, 0, 0], tw)))
        p["wing_nx_in"] = rotvec(qmul(qaxis([0, 0, 1], -a), qaxis([-1, 0, 0], tw)))
        p["wing_pz_in"] = rotvec(qmul(qaxis([1, 0, 0], -a), qaxis([0, 0, 1], tw)))
        p["wing_nz_in"] = rotvec(qmul(qaxis([1, 0, 0], a), qaxis([0, 0, -1], tw)))
        # Outer hinge axes are +z (px, nx) and +x (pz, nz): raising the tip is +, -, -, +.
        for n, sign in (("px", 1), ("nx", -1), ("pz", -1), ("nz", 1)):
            p[f"wing_{n}_out"] = [r6(sign * 0.3 * math.cos(ph + 0.6))]
        poses.append(p)
    return {"flap": poses}


SPORE_AMPLITUDE, SPORE_FEATHER = 0.9, 0.5


# ---------------------------------------------------------------- luxo
def luxo():
    kp = 300.0
    b = [box("base", None, {"type": "free"}, [0, 0.06, 0], 2.0, [0, 0, 0], [0.4, 0.1, 0.4])]
    b.append(capsule("leg", "base", servo("universal", kp, 30, kd_ratio=0.01, axes=[[0, 0, 1], [1, 0, 0]],
                                          lower=[-1.2, -0.8], upper=[1.2, 0.8]),
                     [0, 0.05, 0], 0.5, [0, 0.25, 0], 0.04, 0.42, "y"))
    b.append(box("head", "leg", servo("revolute", kp, 20, kd_ratio=0.01, axis=[0, 0, 1], lower=[-2.0], upper=[2.0]),
                 [0, 0.5, 0], 0.8, [0.12, 0, 0], [0.3, 0.15, 0.2]))
    return {"name": "luxo", "environment": "ground", "description": "Thesis luxo (§5.2.1, Fig. 5.2): base, leg, head; "
            "universal (leg to base) and hinge (head to leg); 3 actuated DoF, hops on the ground.",
            "bodies": b}


def luxo_keys():
    # Eqs. 5.1-5.2 with phi = 0.3, psi = 0.5 over a 1 s cycle, sampled every 0.05 s; A2 = 0.3
    # hops in place (the base controller of Fig. 5.3), 0.5 topples the luxo on its second hop.
    a1, c1, a2, c2, a3, c3, phi, psi = 0.8, -0.6, 0.3, 0.3, 0.0, 0.0, 0.3, 0.5
    poses = []
    for k in range(20):
        t = k / 20
        q1 = a1 * math.sin(2 * math.pi / psi * (t - phi) - math.pi / 2) + c1 if phi <= t <= phi + psi else -a1 + c1
        bell = (lambda a, c: a * math.sin(2 * math.pi / psi * t - math.pi / 2) + c if t <= psi else -a + c)
        poses.append({"head": [r6(q1)], "leg": [r6(bell(a2, c2)), r6(bell(a3, c3))]})
    return {"hop": poses}


# ---------------------------------------------------------------- turtle
def turtle():
    kp = 2000.0
    shell_body = [quad("carapace", 0.3, -0.3, -0.25, 0.25, y=0.0),
                  {"name": "side", "vertices": [[0, -0.1, -0.25], [0, 0.1, -0.25], [0, 0.1, 0.25], [0, -0.1, 0.25]]}]
    b = [box("body", None, {"type": "free"}, [0, 0, 0], 10, [0, 0, 0], [0.6, 0.2, 0.5], shell_body)]
    for side, s in (("r", 1), ("l", -1)):
        b.append(box(f"arm_{side}", "body", servo("ball", kp, 400, kd_ratio=0.01), [0.15, 0, s * 0.25], 0.5,
                     [0, 0, s * 0.25], [0.15, 0.02, 0.5],
                     [quad(f"flipper_{side}", 0.1, -0.1, 0.0, s * 0.5, x0b=0.05, x1b=-0.15)]))
    return {"name": "turtle", "environment": "water", "description": "Thesis turtle (§5.2.1, Fig. 5.2): a body and two "
            "flipper arms on ball joints; 6 actuated DoF; swims in water.", "bodies": b}


def turtle_keys():
    # Eqs. 5.3 (dihedral) and 5.4 (sweep, twist) over a 1 s cycle sampled every 0.05 s.
    a1, c1, a2, c2, a3, c3 = 0.7, 0.0, 0.5, 0.0, 0.6, 0.0
    poses = []
    for k in range(20):
        t = k / 20
        q1 = a1 * math.sin(2 * math.pi * t + math.pi / 2) + c1
        q2 = a2 * math.sin(4 * math.pi * t - math.pi / 2) + c2 if t >= 0.5 else c2
        q3 = a3 * math.sin(4 * math.pi * t - math.pi / 2) + c3 if t >= 0.5 else c3
        p = {}
        for side, s in (("r", 1), ("l", -1)):
            p[f"arm_{side}"] = wing_pose(q1, s, sweep=q2, twist=q3)
        poses.append(p)
    return {"swim": poses}


# ---------------------------------------------------------------- bird
def feather_body(name, parent, offset, length, width, sweep=0.0, centred=False):
    """A feather: a thin shell of `length` along the shaft (pointing back, turned by `sweep`
    about y) and `width` across it, on a passive spring universal joint."""
    dx, dz = -math.cos(sweep), math.sin(sweep)      # shaft direction
    cx, cz = -dz, dx                                 # across the shaft (span side)
    w0, w1 = (-width / 2, width / 2) if centred else (0.0, width)

    def pt(a, w):
        return [r6(dx * a + cx * w), 0, r6(dz * a + cz * w)]

    shell = {"name": name, "vertices": [pt(0, w0), pt(length, w0), pt(length, w1), pt(0, w1)]}
    joint = {"type": "universal", "axes": [[0, 0, 1], [1, 0, 0]], "stiffness": 0.004, "damping": 4e-5}
    mid = pt(length / 2, (w0 + w1) / 2)
    b = box(name, parent, joint, offset, 0.0004, mid, [r6(length), 0.001, r6(abs(width))], [shell])
    return b


def bird():
    kp = 4.0
    b = [box("trunk", None, {"type": "free"}, [0, 20, 0], 0.22, [0, 0, 0], [0.16, 0.07, 0.07])]
    for side, s in (("r", 1), ("l", -1)):
        b.append(box(f"humerus_{side}", "trunk", servo("ball", kp, 3.0, kd_ratio=0.01), [0.03, 0.02, s * 0.035],
                     0.012, [0, 0, s * 0.035], [0.015, 0.01, 0.07]))
        b.append(box(f"ulna_{side}", f"humerus_{side}",
                     servo("universal", kp, 2.0, kd_ratio=0.01, axes=[[0, 1, 0], [0, 0, 1]]),
                     [0, 0, s * 0.07], 0.008, [0, 0, s * 0.04], [0.012, 0.008, 0.08]))
        b.append(box(f"manus_{side}", f"ulna_{side}", servo("revolute", kp, 1.0, kd_ratio=0.01, axis=[0, 1, 0]),
                     [0, 0, s * 0.08], 0.005, [0, 0, s * 0.03], [0.01, 0.006, 0.06]))
        # Flexible feathers (§5.2.1: 10 primaries on the manus, 8 secondaries on the ulna): thin
        # shells on passive spring-damper universal joints that bend (about the span axis z) and
        # twist (about the shaft, x).
        for k in range(8):
            z0 = s * 0.01 * k
            b.append(feather_body(f"secondary{k}_{side}", f"ulna_{side}", [0, 0, r6(z0)], 0.07, s * 0.01))
        for k in range(10):
            z0 = s * 0.006 * k
            b.append(feather_body(f"primary{k}_{side}", f"manus_{side}", [0, 0, r6(z0)], 0.07 + 0.005 * k,
                                  s * 0.009, sweep=-s * 0.05 * k))
    b.append(box("tail", "trunk", servo("universal", kp, 1.0, kd_ratio=0.01, axes=[[0, 0, 1], [1, 0, 0]]),
                 [-0.08, 0, 0], 0.004, [-0.03, 0, 0], [0.06, 0.005, 0.05]))
    # Twelve tail feathers fanned over ±33°.
    for k in range(12):
        ang = (k - 5.5) / 5.5 * 0.58
        b.append(feather_body(f"tail_feather{k}", "tail", [-0.05, 0, r6(0.004 * (k - 5.5))], 0.1, 0.012,
                              sweep=ang, centred=True))
    return {"name": "bird", "description": "Dove-like bird (§5.2.1, Fig. 5.2): trunk, humerus/ulna/"
            "manus per wing (shoulder 3, elbow 2, wrist 1 DoF), a 2-DoF tail; 10 primary and 8 "
            "secondary feathers per wing and 12 tail feathers, thin shells on passive spring "
            "joints that bend and twist; 14 actuated DoF.", "bodies": b}


def bird_keys():
    poses = []
    for k in range(8):
        ph = 2 * math.pi * k / 8
        p = {"tail": [r6(0.1 * math.sin(ph)), 0.0]}
        for side, s in (("r", 1), ("l", -1)):
            p[f"humerus_{side}"] = wing_pose(0.8 * math.cos(ph), s, sweep=0.2 * math.sin(ph))
            p[f"ulna_{side}"] = [r6(s * 0.4 * max(0.0, math.sin(ph))), 0.0]
            p[f"manus_{side}"] = [r6(s * 0.3 * max(0.0, math.sin(ph)))]
        poses.append(p)
    return {"flap": poses}


# ---------------------------------------------------------------- hinge22 (MuJoCo cross-check)
def hinge22():
    """A free-floating tree of 22 hinges with the dragon's mass (bench/compare_mujoco.py)."""
    b = [box("root", None, {"type": "free"}, [0, 20, 0], 30, [0, 0, 0], [0.8, 0.6, 0.5])]
    axes = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    # Two arms of 11 hinges each along +z and -z, plus nothing else.
    for side, s in (("r", 1), ("l", -1)):
        parent = "root"
        for k in range(11):
            name = f"link{k}_{side}"
            b.append(box(name, parent, {"type": "revolute", "axis": axes[k % 3], "kp": 1e4, "kd": 500,
                                        "torque_limit": 5000},
                         [0, 0, s * (0.25 if k == 0 else 0.4)], 3.4 - 0.1 * k, [0, 0, s * 0.2],
                         [0.2, 0.1, 0.4], [quad(f"{name}_m", 0.3, -0.3, 0.0, s * 0.4)]))
            parent = name
    return {"name": "hinge22", "description": "22 hinges in two chains on a free base (cross-check "
            "against MuJoCo).", "bodies": b}


def keyframes(creature, name, poses, frame_time=0.2):
    k = {"creature": creature, "name": name, "frame_time": frame_time}
    if creature in CRUISE:
        k["initial_velocity"] = [CRUISE[creature], 0.0, 0.0]
    k["poses"] = poses
    return k


if __name__ == "__main__":
    for make, keys, ft in ((dragon, dragon_keys, 0.2),
                           (dragon_light, lambda: dragon_keys(DRAGON_LIGHT_TRIM), 0.2), (worm, worm_keys, 0.2), (spore, spore_keys, 0.2),
                           (luxo, luxo_keys, 0.05), (turtle, turtle_keys, 0.05), (bird, bird_keys, 0.05)):
        c = make()
        write(f"{c['name']}.json", c)
        for kname, poses in keys().items():
            write(f"{c['name']}.{kname}.keyframes.json", keyframes(c["name"], kname, poses, ft))
    write("hinge22.json", hinge22())
