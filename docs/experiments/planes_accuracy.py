#!/usr/bin/env python3
"""Accuracy of the in-cell attribute-plane setup, as designed before it was built
(docs/kernels.md §3.3, §9; the product is kernels/src/cellplanes.rs).

Not the product: an integer model of the arithmetic the cells run, written to size the
error before anything was built. Per random triangle (S = 4, F = 10, screen 2047²):

- vertex values quantised as sent (depth integer, colours halved);
- A2 and the numerators exact, A2 normalised to 16 bits (truncated), each mantissa one
  rounded DIVST of the shifted numerator by it, with the host's exponent e;
- the base at the reference pixel from its barycentric weights (2^15 fixed point);
- values sampled at random points of the triangle within the tile's reach of the
  reference pixel, compared with the exact plane of the unquantised values.

Run: python3 docs/experiments/planes_accuracy.py  (about 10 s)
"""
import random

S, F, SIDE, TRIANGLES = 4, 10, 2047, 30000


def divide(n, a2, c):
    """round(n * 2^c / a2) as the cells would form it: a2 > 0 normalised to 16 bits."""
    sd = a2.bit_length() - 16
    a2n = a2 >> sd if sd >= 0 else a2 << -sd
    nu = c - sd
    num = abs(n) << nu if nu >= 0 else abs(n) >> -nu
    q = (num + a2n // 2) // a2n
    return q if n >= 0 else -q


def main():
    random.seed(3)
    worst = {"depth": [], "colour": []}
    for _ in range(TRIANGLES):
        scale = random.choice([4, 16, 64, 512, 2047])
        cx, cy = random.uniform(0, SIDE), random.uniform(0, SIDE)
        clamp = lambda t: int(min(max(t, 0), SIDE) * 16)
        p = [(clamp(cx + random.uniform(-scale, scale)), clamp(cy + random.uniform(-scale, scale)))
             for _ in range(3)]
        (x0, y0), (x1, y1), (x2, y2) = p
        e1x, e1y, e2x, e2y = x1 - x0, y1 - y0, x2 - x0, y2 - y0
        a2 = e1x * e2y - e2x * e1y
        if a2 == 0:
            continue
        sg, a2a = (1 if a2 > 0 else -1), abs(a2)
        a, b = random.random(), random.random()
        if a + b > 1:
            a, b = 1 - a, 1 - b
        xr = int((x0 + a * e1x + b * e2x) // 16) * 16 + 8
        yr = int((y0 + a * e1y + b * e2y) // 16) * 16 + 8
        u, v = xr - x0, yr - y0
        l1 = divide((u * e2y - v * e2x) * sg, a2a, 15)
        l2 = divide((v * e1x - u * e1y) * sg, a2a, 15)
        for name, h in (("depth", 1), ("colour", 2)):
            if h == 1:
                vals = [1 + random.random() * 32765 for _ in range(3)]
            else:
                vals = [(random.random() * 255 + 0.5) * 256 - 32768 for _ in range(3)]
            q = [round(x / h) for x in vals]
            d1, d2 = q[1] - q[0], q[2] - q[0]
            nx, ny = d1 * e2y - d2 * e1y, d2 * e1x - d1 * e2x
            t1, t2 = vals[1] - vals[0], vals[2] - vals[0]
            gx = (t1 * e2y - t2 * e1y) / a2 * 16
            gy = (t2 * e1x - t1 * e2x) / a2 * 16
            e = next((e for e in range(11)
                      if abs(round(gx * 2 ** (F - e))) <= 32767
                      and abs(round(gy * 2 ** (F - e))) <= 32767), None)
            if e is None:
                continue
            c = S + F - e + (h - 1)
            m, my = divide(nx * sg, a2a, c), divide(ny * sg, a2a, c)
            if max(abs(m), abs(my)) > 32767:
                continue
            base = h * (q[0] * 2 ** F + ((l1 * d1 + l2 * d2) * 2 ** F >> 15))
            reach = min(512, 2047 >> e)
            err = 0.0
            for _ in range(20):
                a, b = random.random(), random.random()
                if a + b > 1:
                    a, b = 1 - a, 1 - b
                x, y = x0 + a * e1x + b * e2x, y0 + a * e1y + b * e2y
                dx, dy = (x - xr) / 16, (y - yr) / 16
                if abs(dx) > reach or abs(dy) > reach:
                    continue
                cell = base / 2 ** F + (m * dx + my * dy) * 2 ** e / 2 ** F
                exact = vals[0] + gx * (x - x0) / 16 + gy * (y - y0) / 16
                err = max(err, abs(cell - exact))
            worst[name].append(err)
    for name, errs in worst.items():
        errs.sort()
        n = len(errs)
        print(f"{name}: {n} pieces, error in value units: max {errs[-1]:.2f}, "
              f"99.9% {errs[int(0.999 * n)]:.2f}, median {errs[n // 2]:.2f}")


if __name__ == "__main__":
    main()
