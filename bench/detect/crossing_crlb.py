#!/usr/bin/env python3
"""Cramer-Rao bound of a crossing's position from its two wires (issue 11's rms target).

For a straight wire whose profile is known, the Fisher information per unit length about
its offset is sum_x (d mu / d x0)^2 / mu over the pixels across it (Poisson counts mu = N T
t(x - x0), t the blurred, pixel-integrated transmission of a round or flat wire, averaged
over four sub-pixel phases). A line fitted over L px then has sigma = 1 / sqrt(L I), and a
crossing of two perpendicular lines sqrt(2) sigma of 2-D rms. L = 2 * 0.7 * pitch: the
arms the refinement fits (docs/detection.md, step 6). The conditions of
bench/detect/conditions.py: board steel mu 0.16 / mm, magnification 1.38, blur sigma 0.8
px, 3000 quanta, substrate transmission 0.938. Prints the bound beside the measured rms.

    python3 bench/detect/crossing_crlb.py
"""
import math


def transmission_profile(d_px, mu_mm, mm_per_px, blur, flat, dx=0.01, half=20.0):
    xs = [i * dx - half for i in range(int(2 * half / dx) + 1)]
    r = d_px / 2

    def chord(x):
        if flat:
            return d_px if abs(x) <= r else 0.0
        return 2 * math.sqrt(r * r - x * x) if abs(x) < r else 0.0

    t = [math.exp(-mu_mm * chord(x) * mm_per_px) for x in xs]
    n = int(4 * blur / dx)
    k = [math.exp(-0.5 * (i * dx / blur) ** 2) for i in range(-n, n + 1)]
    s = sum(k)
    k = [v / s for v in k]
    out = []
    for i in range(len(xs)):
        acc = 0.0
        for j, kv in enumerate(k):
            ii = i + j - n
            acc += kv * (t[ii] if 0 <= ii < len(xs) else 1.0)
        out.append(acc)
    return out, dx, half


def information_per_px(profile, dx, half, counts):
    def pixel(c):  # the mean over the pixel [c - 0.5, c + 0.5]
        a = int(round((c - 0.5 + half) / dx))
        b = int(round((c + 0.5 + half) / dx))
        seg = profile[a:b]
        return sum(seg) / len(seg)

    total = 0.0
    phases = (0.0, 0.25, 0.5, 0.75)
    for ph in phases:
        for p in range(-8, 9):
            c = p + ph
            m = counts * pixel(c)
            d = counts * (pixel(c + 0.01) - pixel(c - 0.01)) / 0.02
            total += d * d / m
    return total / len(phases)


def bound(d_px, px_mm, flat, measured, mag=1.38, mu=0.16, blur=0.8, quanta=3000, t_sub=0.938,
          pitch_mm=10.0):
    prof, dx, half = transmission_profile(d_px, mu, px_mm / mag, blur, flat)
    info = information_per_px(prof, dx, half, quanta * t_sub)
    length = 2 * 0.7 * pitch_mm * mag / px_mm
    sigma_line = 1 / math.sqrt(length * info)
    return sigma_line, math.sqrt(2) * sigma_line, measured


def main():
    rows = [  # conditions.py row, wire px, pixel mm, flat, measured rms px (docs/detection.md)
        ("width 2 px round", 2.0, 0.4, False, 0.0946),
        ("width 2 px flat", 2.0, 0.4, True, 0.0862),
        ("width 3 px round", 3.0, 0.4, False, 0.0683),
        ("width 3 px flat", 3.0, 0.4, True, 0.0595),
        ("base (4.59 px flat at 0.3 mm)", 4.59, 0.3, True, 0.0400),
    ]
    print("| condition | line sigma px | crossing rms bound px | measured rms px | measured / bound |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, d, px, flat, meas in rows:
        s, b, m = bound(d, px, flat, meas)
        print("| %s | %.4f | %.4f | %.4f | %.2f |" % (name, s, b, m, m / b))


if __name__ == "__main__":
    main()
