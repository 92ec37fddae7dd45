#!/usr/bin/env python3
"""Log-log work-precision plot (error on x, time on y) from `frostbed bench profile --format json`.

Usage: frostbed bench profile --format json | python3 docs/plot_work_precision.py > docs/work-precision.svg
Plain SVG, no dependencies.
"""
import json, math, sys

data = json.load(sys.stdin)
rows = data["rows"]
W, H, L, R, T, B = 640, 440, 80, 20, 30, 60
xs = [max(r["max_rel_error"], 1e-16) for r in rows]
ys = [r["seconds_per_profile"] for r in rows]
x0, x1 = math.floor(math.log10(min(xs))), math.ceil(math.log10(max(xs)))
y0, y1 = math.floor(math.log10(min(ys))), math.ceil(math.log10(max(ys)))
px = lambda x: L + (math.log10(x) - x0) / (x1 - x0) * (W - L - R)
py = lambda y: H - B - (math.log10(y) - y0) / (y1 - y0) * (H - T - B)
colors = {"riemann": "#d62728", "ode-dp45": "#1f77b4", "frostbed": "#2ca02c"}
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>']
for e in range(x0, x1 + 1):
    out.append(f'<line x1="{px(10**e):.1f}" y1="{T}" x2="{px(10**e):.1f}" y2="{H-B}" stroke="#ddd"/>')
    out.append(f'<text x="{px(10**e):.1f}" y="{H-B+16}" text-anchor="middle">1e{e}</text>')
for e in range(y0, y1 + 1):
    out.append(f'<line x1="{L}" y1="{py(10**e):.1f}" x2="{W-R}" y2="{py(10**e):.1f}" stroke="#ddd"/>')
    out.append(f'<text x="{L-6}" y="{py(10**e)+4:.1f}" text-anchor="end">1e{e}</text>')
out.append(f'<rect x="{L}" y="{T}" width="{W-L-R}" height="{H-T-B}" fill="none" stroke="black"/>')
out.append(f'<text x="{(L+W-R)/2}" y="{H-20}" text-anchor="middle">max relative error of 200 bin means (vs 50-digit reference)</text>')
out.append(f'<text x="18" y="{(T+H-B)/2}" text-anchor="middle" transform="rotate(-90 18 {(T+H-B)/2})">seconds per profile</text>')
for i, (m, c) in enumerate(colors.items()):
    pts = [(px(max(r["max_rel_error"], 1e-16)), py(r["seconds_per_profile"])) for r in rows if r["method"] == m]
    out.append('<polyline fill="none" stroke="%s" stroke-width="2" points="%s"/>' % (c, " ".join(f"{a:.1f},{b:.1f}" for a, b in pts)))
    out += [f'<circle cx="{a:.1f}" cy="{b:.1f}" r="3.5" fill="{c}"/>' for a, b in pts]
    out.append(f'<rect x="{W-R-150}" y="{T+10+18*i}" width="12" height="12" fill="{c}"/><text x="{W-R-132}" y="{T+20+18*i}">{m}</text>')
out.append("</svg>")
print("\n".join(out))
