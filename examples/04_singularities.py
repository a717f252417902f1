"""04 — Singularities: analyse, explain, search, and how they are felt nearby.

Analyses the planar 2-link arm stretched out (a boundary singularity), the spherical wrist at
theta5 = 0 (an internal one: its first and third roll axes line up), searches the PUMA 560 for its
wrist, elbow and shoulder singularities, and prints how the joint rates a unit tip velocity needs grow
near a singular pose through the pseudo-inverse and stay bounded with damped least squares.

    python examples/04_singularities.py                  # print
    python examples/04_singularities.py --plot           # also write diffik-plots/felt_singularity.png
    python examples/04_singularities.py --plot --out DIR # ... into DIR (needs pip install "diffik[plot]")
"""

import argparse
import pathlib

import numpy as np

import diffik as dk

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--plot", action="store_true", help="also write felt_singularity.png (matplotlib)")
parser.add_argument("--out", default="diffik-plots", help="folder for the figure (default ./diffik-plots)")
args = parser.parse_args()
np.set_printoptions(precision=4, suppress=True)

arm = dk.robots.planar2()
rep = dk.analyze(arm, [0.3, 0.0], task="position")
print("== planar2 stretched out, theta2 = 0 ==")
print(rep.explain())

wrist = dk.robots.spherical_wrist()
rep = dk.analyze(wrist, [0.3, 0.0, -0.8])
print("== spherical wrist, theta5 = 0 ==")
print(rep.explain())

print("== a regular pose of the Panda ==")
panda = dk.robots.panda()
rep = dk.analyze(panda, panda.neutral())
print("singular values:", rep.singular_values, "manipulability:", f"{rep.manipulability:.4f}")
print(
    "translational part:", rep.translational["singular_values"], "rotational part:", rep.rotational["singular_values"]
)

print("== search: PUMA 560 ==")
for r in dk.find_singularities(dk.robots.puma560()):
    print(f"{r.name or '?':9s} {r.kind:9s} q = {np.round(r.q, 4) + 0.0}  lost sigma = {r.lost_singular_values}")

print("== felt: joint-rate norm for a unit tip velocity along the lost direction ==")
felt = {
    "planar2, theta2": dk.felt_singularity(arm, [0.3, 0.0], joint=1, task="position"),
    "wrist, theta5": dk.felt_singularity(wrist, [0.3, 0.0, -0.8], joint=1),
}
for label, f in felt.items():
    print(label)
    for i in range(0, len(f.distance), 10):
        print(
            f"  d = {f.distance[i]:8.1e} rad: pinv {f.pinv_rate[i]:10.3e}   DLS {f.dls_rate[i]:7.3f} (bound {f.dls_bound:g})"
        )

if args.plot:
    try:
        from diffik.plots import plot_felt_singularity
    except ImportError as e:
        raise SystemExit(f"--plot needs matplotlib: pip install 'diffik[plot]' ({e})") from None

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "felt_singularity.png"
    plot_felt_singularity(felt, path=str(path))
    print("wrote", path)
