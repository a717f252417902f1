"""The figure of docs/trees.md: Talos's kinematic tree as diffik loads it (free-flyer base).

Run:  python benchmarks/tree_figure.py [--out docs/img/talos_tree.png]

Joints are nodes, each joined to its parent joint (``Model.parents``); the number in a node is the
joint's index, which is also its place in diffik's (and Pinocchio's) depth-first order. Below each
node: where the joint's value starts in q and its rate in v. The four end frames (soles and gripper
bases) hang as squares from the last joint moving them (``Model.frame_parents``). Needs matplotlib and
example-robot-data; without either it says so and stops.
"""

from __future__ import annotations

import argparse
import os
import sys

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
from _robots import WHOLE, find_data_file  # noqa: E402

ENDS = ("left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link")
LIMBS = {  # name prefix -> (legend label, colour)
    "root": ("free-flyer base (nq 7, nv 6)", "#444444"),
    "leg_left": ("left leg", "#1f77b4"),
    "leg_right": ("right leg", "#17becf"),
    "torso": ("torso", "#8c564b"),
    "arm_left": ("left arm", "#d62728"),
    "gripper_left": ("left arm", "#d62728"),
    "arm_right": ("right arm", "#ff7f0e"),
    "gripper_right": ("right arm", "#ff7f0e"),
    "head": ("head", "#2ca02c"),
}


def layout(parents: list[int | None]) -> tuple[list[float], list[int]]:
    """x of each joint (leaves one apart, a parent over the middle of its children) and its depth."""
    children: dict[int | None, list[int]] = {}
    for j, p in enumerate(parents):
        children.setdefault(p, []).append(j)
    x = [0.0] * len(parents)
    depth = [0] * len(parents)
    next_leaf = [0.0]

    def place(j: int, d: int) -> None:
        depth[j] = d
        kids = children.get(j, [])
        for k in kids:
            place(k, d + 1)
        if kids:
            x[j] = (x[kids[0]] + x[kids[-1]]) / 2
        else:
            x[j] = next_leaf[0]
            next_leaf[0] += 1.0

    for root in children.get(None, []):
        place(root, 0)
    return x, depth


def limb(name: str) -> tuple[str, str]:
    for prefix, style in LIMBS.items():
        if name.startswith(prefix):
            return style
    return ("other", "#7f7f7f")


def draw(robot: dk.Model, out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    x, depth = layout(robot.parents)
    fig, ax = plt.subplots(figsize=(11, 7.5))
    for j, p in enumerate(robot.parents):
        if p is not None:
            ax.plot([x[p], x[j]], [-depth[p], -depth[j]], color="#999999", lw=1.2, zorder=1)
    for j, name in enumerate(robot.joint_names):
        _, colour = limb(name)
        marker = "h" if robot.joint_kinds[j] == "free-flyer" else "o"
        ax.scatter(x[j], -depth[j], s=330, marker=marker, color=colour, edgecolor="black", zorder=3)
        ax.text(x[j], -depth[j], str(j), ha="center", va="center", fontsize=7, color="white", zorder=4)
        ax.text(x[j] + 0.15, -depth[j], f"q{robot.idx_q(name)} v{robot.idx_v(name)}", fontsize=6, va="center", zorder=4)
    has_children = {p for p in robot.parents if p is not None}
    for name in ENDS:
        j = robot.frame_parents[robot.frame_names.index(name)]
        # below the joint, or beside it when a child joint is below (the gripper joint after the wrist)
        fx, fy = (x[j] - 0.4, -depth[j] - 0.5) if j in has_children else (x[j], -depth[j] - 0.8)
        ax.plot([x[j], fx], [-depth[j], fy], color="#999999", lw=1.0, ls=":", zorder=1)
        ax.scatter(fx, fy, s=120, marker="s", color="white", edgecolor="black", zorder=3)
        ax.text(fx, fy - 0.3, name, ha="center", va="top", fontsize=7)
    handles, seen = [], set()
    for label, colour in LIMBS.values():
        if label in seen:
            continue
        seen.add(label)
        marker = "h" if label.startswith("free") else "o"
        handles.append(
            Line2D([], [], marker=marker, ls="", color=colour, markeredgecolor="black", markersize=10, label=label)
        )
    handles.append(Line2D([], [], marker="s", ls="", color="white", markeredgecolor="black", label="end frame"))
    handles.append(Line2D([], [], color="#999999", label="child joint - parent joint"))
    ax.legend(handles=handles, loc="lower left", fontsize=8, frameon=True)
    ax.set_title(
        f"Talos (talos_reduced.urdf) as diffik.Model: {len(robot.joint_names)} joints, nq = {robot.nq}, "
        f"nv = {robot.nv}; node = joint index (depth-first order), qi vi = where its value and rate start",
        fontsize=9,
    )
    ax.set_axis_off()
    ax.set_ylim(min(-d for d in depth) - 2.2, 0.6)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "docs", "img", "talos_tree.png"))
    args = ap.parse_args()
    path = find_data_file(*WHOLE["talos"])
    if path is None:
        sys.exit("example-robot-data is not installed (pip install example-robot-data): no Talos to draw")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        sys.exit('matplotlib is not installed (pip install "diffik[demo]")')
    robot = dk.Model.from_urdf(str(path), floating_base="free")
    draw(robot, args.out)
    print(f"wrote {os.path.normpath(args.out)}")


if __name__ == "__main__":
    main()
