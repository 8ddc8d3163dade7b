#!/usr/bin/env python3
"""Writes the labelled recording corpus of tests/recordings (deterministic; run from anywhere).

Each recording is a map-view session (viewport 1000 x 800 points, a 1 km box filling the centred
800 x 800 square) whose header carries the label of what the user meant:

  layer     taps (pen, mouse, finger before any pen), with and without pressure
  river     open curves: meanders, straight lines, zigzags, spirals, hairpin bends, hooks,
            horseshoes whose ends come close
  deposit   closed curves: circles, ellipses, blobs, hand-drawn polygons, small gaps, overshoot;
            triangles, rectangles and lobes started at a corner, ending short of it or past it
  erode     closed curves drawn with the area mode set to erode
  delete    fast scribbles over the river the test's base scene has along the middle
  palm      a pen stroke (a river) with palm contacts before, during and after it
  navigate  finger gestures (drags, pinches, two- and three-finger taps) after the pen was seen

and section-view sessions on the south face of the box (1000 m long, 300 m high, so the section
fills the 1000 x 300 band in the middle of the viewport), over three flat layers:

  horizon        layer boundaries drawn across most of the section, either way
  section-fault  a steep curve through the layers, then a short force arrow towards or away
  sea            taps on the section (the sea level at their height)

Strokes are sampled like real devices (pen 240 or 120 Hz, mouse 125 Hz, finger 60 Hz), at slow,
normal and fast speeds, with tremor and jitter, pressure ramps or no pressure at all.
"""

import json
import math
import os
import random

OUT = os.path.dirname(os.path.abspath(__file__))
VIEWPORT = (1000.0, 800.0)
rng = random.Random(20261213)


def header(label, mode=None, section=False):
    h = {"geosketch_recording": 1, "viewport": list(VIEWPORT), "view": "map", "label": label}
    if section:
        h["view"] = "section"
        h["section"] = {"from": [0.0, 0.0], "to": [1000.0, 0.0]}
    if mode:
        h["mode"] = mode
    return h


# The south face in the section view: s = x, z = 300 m at y = 250, 0 m at y = 550.
def on_section(s, z):
    return (s, 550.0 - z)


def resample(path, spacing):
    """Points every `spacing` along a polyline."""
    out = [path[0]]
    carry = 0.0
    for (x0, y0), (x1, y1) in zip(path, path[1:]):
        seg = math.hypot(x1 - x0, y1 - y0)
        d = spacing - carry
        while d <= seg:
            t = d / seg
            out.append((x0 + (x1 - x0) * t, y0 + (y1 - y0) * t))
            d += spacing
        carry = seg - (d - spacing)
    out.append(path[-1])
    return out


def length(path):
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:]))


def stroke(path, kind="pen", speed=600.0, rate_hz=240.0, jitter=0.5, tremor=0.8,
           pressure=True, t0=0.0, pointer=1):
    """Samples of a pointer drawing `path` (screen points) at `speed` points per second."""
    dt = 1000.0 / rate_hz
    spacing = max(speed * dt / 1000.0, 0.05)
    pts = resample(path, spacing) if len(path) > 1 else path * 3
    n = len(pts)
    phase0, base = rng.uniform(0, 6.3), rng.uniform(0.35, 0.85)
    samples = []
    for k, (x, y) in enumerate(pts):
        wob = tremor * math.sin(k * 0.21 + phase0)
        x += rng.gauss(0, jitter) + wob
        y += rng.gauss(0, jitter) + 0.7 * wob
        ph = "down" if k == 0 else ("up" if k == n - 1 else "move")
        p = None
        if pressure:
            ramp = min(1.0, (k + 1) / 8.0, (n - k) / 6.0)
            p = max(0.0, min(1.0, base * (0.5 + 0.5 * ramp) + rng.gauss(0, 0.02)))
        samples.append({"t_ms": round(t0 + k * dt, 3), "id": pointer, "kind": kind, "phase": ph,
                        "x": round(x, 2), "y": round(y, 2), "pressure": None if p is None else round(p, 3)})
    return samples


def device():
    """A random drawing device: (kind, rate, pressure?)."""
    r = rng.random()
    if r < 0.55:
        return "pen", rng.choice([240.0, 120.0]), True
    if r < 0.75:
        return "pen", 240.0, False
    return "mouse", 125.0, False


def speed():
    return rng.choice([150.0, 400.0, 700.0, 1200.0, 2500.0])


def inside(p):
    return (max(110.0, min(890.0, p[0])), max(10.0, min(790.0, p[1])))


def write(label, index, h, samples):
    folder = os.path.join(OUT, label)
    os.makedirs(folder, exist_ok=True)
    samples.sort(key=lambda s: s["t_ms"])
    with open(os.path.join(folder, f"{label}-{index:03}.jsonl"), "w") as f:
        f.write(json.dumps(h) + "\n")
        for s in samples:
            f.write(json.dumps(s) + "\n")


# --- shapes ---------------------------------------------------------------------------------

def meander():
    x0, x1 = sorted((rng.uniform(120, 450), rng.uniform(550, 880)))
    yc, amp, lam, ph = rng.uniform(150, 650), rng.uniform(20, 120), rng.uniform(150, 400), rng.uniform(0, 6.3)
    tilt = rng.uniform(-0.4, 0.4)
    pts = [inside((x, yc + amp * math.sin(2 * math.pi * x / lam + ph) + tilt * (x - x0)))
           for x in [x0 + (x1 - x0) * k / 60 for k in range(61)]]
    return pts[::-1] if rng.random() < 0.5 else pts


def straight():
    a = inside((rng.uniform(130, 870), rng.uniform(30, 770)))
    ang, ln = rng.uniform(0, 6.3), rng.uniform(150, 600)
    b = inside((a[0] + ln * math.cos(ang), a[1] + ln * math.sin(ang)))
    if math.hypot(b[0] - a[0], b[1] - a[1]) < 100:
        b = inside((a[0] - ln * math.cos(ang), a[1] - ln * math.sin(ang)))
    return [a, b]


def zigzag():
    n = rng.randint(3, 7)
    x0, y0 = rng.uniform(150, 400), rng.uniform(150, 650)
    step, amp = rng.uniform(60, 110), rng.uniform(40, 120)
    return [inside((x0 + k * step, y0 + (amp if k % 2 else -amp) * 0.5)) for k in range(n + 1)]


def spiral():
    cx, cy = rng.uniform(350, 650), rng.uniform(250, 550)
    turns, r0, r1 = rng.uniform(1.3, 2.3), rng.uniform(20, 50), rng.uniform(150, 250)
    d = rng.choice([1, -1])
    pts = []
    for k in range(200):
        t = k / 199
        a = d * 2 * math.pi * turns * t
        r = r0 + (r1 - r0) * t
        pts.append(inside((cx + r * math.cos(a), cy + r * math.sin(a))))
    return pts[::-1] if rng.random() < 0.5 else pts


def hairpin():
    x, y = rng.uniform(200, 700), rng.uniform(200, 350)
    h, w = rng.uniform(220, 380), rng.uniform(70, 120)
    pts = [(x, y + h * k / 20) for k in range(21)]
    pts += [(x + w / 2 - w / 2 * math.cos(math.pi * k / 20), y + h + w / 2 * math.sin(math.pi * k / 20)) for k in range(1, 21)]
    pts += [(x + w, y + h - h * k / 20) for k in range(1, 21)]
    return [inside(p) for p in pts]


def hooked(path):
    """A small hook at the end, as when the pen lifts."""
    (xa, ya), (xb, yb) = path[-2], path[-1]
    d = math.hypot(xb - xa, yb - ya) or 1
    nx, ny = -(yb - ya) / d, (xb - xa) / d
    return path + [(xb + 6 * nx, yb + 6 * ny)]


def ellipse(closed_extra=0.0, gap=0.0):
    cx, cy = rng.uniform(300, 700), rng.uniform(200, 600)
    rx = rng.uniform(40, 300)
    ry = rx * rng.uniform(0.4, 1.0)
    rot, start, d = rng.uniform(0, 3.14), rng.uniform(0, 6.3), rng.choice([1, -1])
    sweep = 2 * math.pi * (1 + closed_extra - gap)
    pts = []
    for k in range(121):
        a = start + d * sweep * k / 120
        x, y = rx * math.cos(a), ry * math.sin(a)
        pts.append(inside((cx + x * math.cos(rot) - y * math.sin(rot), cy + x * math.sin(rot) + y * math.cos(rot))))
    return pts


def blob():
    cx, cy, r = rng.uniform(300, 700), rng.uniform(250, 550), rng.uniform(60, 250)
    lobes = [(rng.randint(2, 5), rng.uniform(0.05, 0.25), rng.uniform(0, 6.3)) for _ in range(2)]
    start = rng.uniform(0, 6.3)
    return [inside((cx + r * (1 + sum(a * math.sin(f * t + p) for f, a, p in lobes)) * math.cos(t),
                    cy + r * (1 + sum(a * math.sin(f * t + p) for f, a, p in lobes)) * math.sin(t)))
            for t in [start + 2 * math.pi * k / 100 for k in range(101)]]


def polygon():
    n = rng.choice([3, 4, 4, 5, 6])
    cx, cy, r = rng.uniform(300, 700), rng.uniform(250, 550), rng.uniform(70, 260)
    start = rng.uniform(0, 6.3)
    corners = [(cx + r * math.cos(start + 2 * math.pi * k / n) * rng.uniform(0.85, 1.15),
                cy + r * math.sin(start + 2 * math.pi * k / n) * rng.uniform(0.85, 1.15)) for k in range(n)]
    corners.append(corners[0])
    return [inside(p) for p in corners]


def scribble():
    n = rng.randint(6, 14)
    cx, cy = rng.uniform(350, 650), 400 + rng.uniform(-20, 20)
    amp = rng.uniform(50, 140)
    drift = rng.uniform(4, 12)
    horizontal = rng.random() < 0.5
    pts = []
    for k in range(n + 1):
        off = (k - n / 2) * drift
        side = amp / 2 if k % 2 else -amp / 2
        pts.append((cx + side, cy + off) if horizontal else (cx + off, cy + side))
    return pts


# --- the corpus -----------------------------------------------------------------------------

def taps(count):
    for i in range(count):
        kind = rng.choice(["pen", "pen", "mouse", "touch"])
        x, y = rng.uniform(150, 850), rng.uniform(50, 750)
        n = rng.randint(1, 6)
        dur = rng.uniform(20, 250)
        pressure = kind == "pen" and rng.random() < 0.7
        samples = []
        for k in range(n + 1):
            ph = "down" if k == 0 else ("up" if k == n else "move")
            p = round(rng.uniform(0.2, 0.9), 3) if pressure else None
            samples.append({"t_ms": round(dur * k / n, 2), "id": 1, "kind": kind, "phase": ph,
                            "x": round(x + rng.gauss(0, 1.0), 2), "y": round(y + rng.gauss(0, 1.0), 2), "pressure": p})
        write("layer", i, header("layer"), samples)


def rivers(count):
    makers = [meander] * 5 + [straight] * 2 + [zigzag] * 2 + [spiral] * 2 + [hairpin] * 1
    for i in range(count):
        path = rng.choice(makers)()
        if rng.random() < 0.3:
            path = hooked(path)
        kind, rate, pressure = device()
        write("river", i, header("river"),
              stroke(path, kind, speed(), rate, jitter=rng.choice([0.0, 0.5, 1.5]), pressure=pressure))


def areas(label, count, mode=None):
    for i in range(count):
        r = rng.random()
        if r < 0.3:
            path = ellipse()
        elif r < 0.5:
            path = blob()
        elif r < 0.65:
            path = polygon()
        elif r < 0.83:
            path = ellipse(gap=rng.uniform(0.03, 0.09))
        else:
            path = ellipse(closed_extra=rng.uniform(0.05, 0.2))
        kind, rate, pressure = device()
        write(label, i, header(label, mode),
              stroke(path, kind, speed(), rate, jitter=rng.choice([0.0, 0.5, 1.5]), pressure=pressure))


def deletes(count):
    for i in range(count):
        kind, rate, pressure = device()
        write("delete", i, header("delete"),
              stroke(scribble(), kind, rng.uniform(1200, 3000), rate, jitter=0.5, tremor=0.3, pressure=pressure))


def palms(count):
    for i in range(count):
        pen = stroke(meander(), "pen", rng.choice([300.0, 600.0, 1000.0]), 240.0, pressure=True, t0=200.0)
        t_down, t_up = pen[0]["t_ms"], pen[-1]["t_ms"]
        samples = list(pen)
        for c in range(rng.randint(1, 3)):
            when = rng.choice(["during", "after", "before"])
            if when == "during":
                start = rng.uniform(t_down + 10, max(t_down + 11, t_up - 50))
            elif when == "after":
                start = t_up + rng.uniform(20, 300)
            else:
                start = t_down - rng.uniform(40, 200)
            x, y = rng.uniform(500, 900), rng.uniform(450, 780)
            steps = rng.randint(3, 12)
            for k in range(steps + 1):
                ph = "down" if k == 0 else ("up" if k == steps else "move")
                samples.append({"t_ms": round(start + k * 16.7, 2), "id": 10 + c, "kind": "touch", "phase": ph,
                                "x": round(x + k * rng.uniform(-4, 4), 2), "y": round(y + k * rng.uniform(-4, 4), 2), "pressure": None})
        # A hover of the pen before it all, as pens report.
        samples.append({"t_ms": 0.0, "id": 1, "kind": "pen", "phase": "hover", "x": 500.0, "y": 400.0, "pressure": None})
        write("palm", i, header("palm"), samples)


def navigation(count):
    for i in range(count):
        samples = [{"t_ms": 0.0, "id": 1, "kind": "pen", "phase": "hover", "x": 500.0, "y": 400.0, "pressure": None}]
        t = 600.0
        for g in range(rng.randint(1, 3)):
            kind = rng.choice(["drag", "pinch", "tap2", "tap3"])
            fingers = {"drag": 1, "pinch": 2, "tap2": 2, "tap3": 3}[kind]
            xs = [(rng.uniform(300, 700) + 120 * f, rng.uniform(200, 600)) for f in range(fingers)]
            steps = 1 if kind.startswith("tap") else rng.randint(8, 25)
            for f, (x, y) in enumerate(xs):
                samples.append({"t_ms": round(t + f * 5, 2), "id": 20 + f, "kind": "touch", "phase": "down",
                                "x": round(x, 2), "y": round(y, 2), "pressure": None})
            for k in range(1, steps + 1):
                for f, (x, y) in enumerate(xs):
                    if kind == "drag":
                        nx, ny = x + 12 * k, y + 5 * k
                    elif kind == "pinch":
                        nx, ny = x + (8 * k if f else -8 * k), y
                    else:
                        nx, ny = x + 1, y
                    ph = "up" if k == steps else "move"
                    samples.append({"t_ms": round(t + 30 + k * 16.7 + f, 2), "id": 20 + f, "kind": "touch", "phase": ph,
                                    "x": round(nx, 2), "y": round(ny, 2), "pressure": None})
            t += 60 + steps * 16.7 + rng.uniform(200, 600)
        write("navigate", i, header("navigate"), samples)


def horizons(count):
    for i in range(count):
        s0, s1 = rng.uniform(10, 250), rng.uniform(750, 990)
        z0, amp, lam, ph = rng.uniform(60, 250), rng.uniform(0, 30), rng.uniform(200, 900), rng.uniform(0, 6.3)
        tilt = rng.uniform(-0.08, 0.08)
        pts = [on_section(s, z0 + amp * math.sin(2 * math.pi * s / lam + ph) + tilt * (s - 500))
               for s in [s0 + (s1 - s0) * k / 60 for k in range(61)]]
        if rng.random() < 0.5:
            pts = pts[::-1]
        kind, rate, pressure = device()
        write("horizon", i, header("horizon", section=True),
              stroke(pts, kind, speed(), rate, jitter=rng.choice([0.0, 0.5, 1.5]), pressure=pressure))


def section_faults(count):
    for i in range(count):
        s_top, dip = rng.uniform(300, 700), rng.uniform(50, 80)
        run = 260.0 / math.tan(math.radians(dip)) * rng.choice([1, -1])
        curve = [on_section(s_top + run * k / 30 + rng.uniform(-1, 1), 280 - 260 * k / 30) for k in range(31)]
        if rng.random() < 0.3:
            curve = curve[::-1]
        kind, rate, pressure = device()
        first = stroke(curve, kind, speed(), rate, jitter=0.5, pressure=pressure)
        # The arrow beside the fault, at mid height, pointing towards it or away.
        side = rng.choice([1, -1])
        z = rng.uniform(80, 200)
        near, far = s_top + run * (280 - z) / 260 + side * 40, s_top + run * (280 - z) / 260 + side * rng.uniform(120, 220)
        a, b = (on_section(far, z), on_section(near, z)) if rng.random() < 0.5 else (on_section(near, z), on_section(far, z))
        t0 = first[-1]["t_ms"] + rng.uniform(300, 900)
        second = stroke([a, b], kind, rng.uniform(300, 900), rate, jitter=0.3, pressure=pressure, t0=t0)
        write("section-fault", i, header("section-fault", section=True), first + second)


def section_taps(count):
    for i in range(count):
        kind = rng.choice(["pen", "pen", "mouse"])
        x, y = on_section(rng.uniform(50, 950), rng.uniform(20, 280))
        n = rng.randint(1, 5)
        dur = rng.uniform(20, 200)
        samples = [{"t_ms": round(dur * k / n, 2), "id": 1, "kind": kind,
                    "phase": "down" if k == 0 else ("up" if k == n else "move"),
                    "x": round(x + rng.gauss(0, 0.8), 2), "y": round(y + rng.gauss(0, 0.8), 2), "pressure": None}
                   for k in range(n + 1)]
        write("sea", i, header("sea", section=True), samples)


def corner_shape():
    """A closed shape drawn from one of its corners, as people draw deltas: a triangle from its
    apex, a rectangle or a lobe (a teardrop) from a corner; the corners a little rounded or
    sloppy. Returns the outline from the start corner round to it again."""
    cx, cy, r = rng.uniform(320, 680), rng.uniform(260, 540), rng.uniform(70, 240)
    kind = rng.choice(["triangle", "triangle", "rectangle", "lobe"])
    rot = rng.uniform(0, 6.3)
    if kind == "lobe":
        # A teardrop: the apex at t = 0, widening to a round end.
        pts = []
        for k in range(81):
            t = 2 * math.pi * k / 80
            rr = r * math.sin(t / 2) ** 1.5
            pts.append((rr * math.cos(t) * 1.3, rr * math.sin(t)))
    else:
        n = 3 if kind == "triangle" else 4
        aspect = rng.uniform(0.5, 1.0)
        corners = [(r * math.cos(2 * math.pi * k / n + math.pi / n) * rng.uniform(0.85, 1.15),
                    aspect * r * math.sin(2 * math.pi * k / n + math.pi / n) * rng.uniform(0.85, 1.15))
                   for k in range(n)]
        # Sloppy corners: each cut off by a short rounded step.
        round_by = rng.choice([0.0, 0.04, 0.1])
        pts = []
        for k in range(n):
            a, b = corners[k], corners[(k + 1) % n]
            for j in range(1, 11):
                u = j / 10
                if round_by and (u < round_by or u > 1 - round_by):
                    continue
                pts.append((a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u))
        pts = [corners[0]] + pts
    if rng.random() < 0.5:
        pts = pts[::-1]
    c, s_ = math.cos(rot), math.sin(rot)
    return [(cx + x * c - y * s_, cy + x * s_ + y * c) for x, y in pts]


def cut_or_overshoot(path):
    """Ends the outline short of its start (a gap of 2 to 8 % of its length) or past it,
    retracing its first stretch (up to 5 %)."""
    total = length(path)
    dense = resample(path, total / 400)
    if rng.random() < 0.6:
        gap = rng.uniform(0.02, 0.08)
        return dense[: max(3, int(len(dense) * (1 - gap)))]
    over = rng.uniform(0.0, 0.05)
    return dense + dense[1 : 1 + int(len(dense) * over)]


def horseshoe():
    """An open bend whose ends come close but do not meet: most of a loop, the gap between
    its ends a fifth to a third of its size."""
    cx, cy, r = rng.uniform(330, 670), rng.uniform(280, 520), rng.uniform(90, 240)
    gap = rng.uniform(0.17, 0.28)
    start, d = rng.uniform(0, 6.3), rng.choice([1, -1])
    ry = r * rng.uniform(0.6, 1.0)
    return [inside((cx + r * math.cos(start + d * 2 * math.pi * (1 - gap) * k / 90),
                    cy + ry * math.sin(start + d * 2 * math.pi * (1 - gap) * k / 90)))
            for k in range(91)]


def corner_areas(label, first, count, mode=None):
    for i in range(first, first + count):
        path = [inside(p) for p in cut_or_overshoot(corner_shape())]
        kind, rate, pressure = device()
        write(label, i, header(label, mode),
              stroke(path, kind, speed(), rate, jitter=rng.choice([0.0, 0.5, 1.5]), pressure=pressure))


def horseshoes(first, count):
    for i in range(first, first + count):
        kind, rate, pressure = device()
        write("river", i, header("river"),
              stroke(horseshoe(), kind, speed(), rate, jitter=rng.choice([0.0, 0.5, 1.5]), pressure=pressure))


taps(35)
rivers(55)
areas("deposit", 35)
areas("erode", 15, "erode")
deletes(25)
palms(20)
navigation(20)
horizons(25)
section_faults(20)
section_taps(10)
# Closed shapes started at a corner, and rivers whose ends come close (after the rest, so
# that the recordings above stay as they were).
corner_areas("deposit", 35, 40)
corner_areas("erode", 15, 15, "erode")
horseshoes(55, 20)
