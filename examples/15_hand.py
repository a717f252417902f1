"""15 — A hand closing on a ball: four fingertips to position targets at once (multi-target IK).

The Allegro right hand (example-robot-data's allegro_right_hand.urdf) on its fixed palm: 16 joints,
four per finger (index, middle, ring, thumb), poses in the palm's frame (m). The ball is centred where
the four fingertips gather when every joint is at the middle of its range; each fingertip's target is
the point of the ball's surface nearest to it there. Only positions matter (a fingertip touching a
ball may have any orientation): ``masks={tip: "position"}``, three rows per fingertip, 12 in all for
16 joints.

``dk.ik(robot, targets={tip: T}, masks=...)`` drives all four at once within the joint limits. On a
ball of 4 cm radius every fingertip gets there; on one of 3 cm the thumb's target is out of its reach
(200 000 random thumb configurations get no nearer than 4.8 mm): the solve ends ``"stalled"``, the
other three met and the thumb as near as it gets, reported per fingertip by ``result.met`` and
``result.errors``, not as an exception. Without example-robot-data
(pip install example-robot-data) it says so and stops. See docs/wholebody.md.
"""

import pathlib
import site
import sys

import numpy as np

import diffik as dk

ERD = pathlib.Path("cmeel.prefix", "share", "example-robot-data", "robots")


def robot_file(relative: str) -> pathlib.Path | None:
    """`relative` under example-robot-data in one of this interpreter's site-packages, or None."""
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        path = pathlib.Path(base) / ERD / relative
        if path.is_file():
            return path
    return None


path = robot_file("allegro_hand_description/urdf/allegro_right_hand.urdf")
if path is None:
    print("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped")
    sys.exit(0)

hand = dk.Model.from_urdf(str(path))
tips = {"index": "link_3.0_tip", "middle": "link_7.0_tip", "ring": "link_11.0_tip", "thumb": "link_15.0_tip"}

# The ball's centre: the mean of the fingertips at the middle of the joints' ranges (palm frame, m).
q_mid = 0.5 * (hand.lower + hand.upper)
near = {name: hand.fk(q_mid, tip)[:3, 3] for name, tip in tips.items()}
centre = np.mean(list(near.values()), axis=0)
print(f"Allegro hand, {hand.nq} joints; the ball's centre {np.round(1000 * centre, 1) + 0.0} mm in the palm frame")


def grasp(radius: float) -> None:
    """Every fingertip to the ball's surface (radius m) nearest to it at q_mid; prints each one's error."""
    targets = {}
    for name, tip in tips.items():
        T = np.eye(4)  # only its position is used: the mask drops the rotation rows
        T[:3, 3] = centre + radius * (near[name] - centre) / np.linalg.norm(near[name] - centre)
        targets[tip] = T
    res = dk.ik(hand, targets=targets, masks={tip: "position" for tip in tips.values()}, q0=hand.neutral())
    print(f"ball of {100 * radius:.0f} cm: {res.status} after {res.iterations} iterations, {1e3 * res.elapsed:.2f} ms")
    for name, tip in tips.items():
        # the error of the selected rows (positions), m; checked against forward kinematics
        error = res.errors[tip][0]
        assert np.isclose(error, np.linalg.norm(hand.fk(res.q, tip)[:3, 3] - targets[tip][:3, 3]), atol=1e-12)
        print(f"  {name:<6} {1000 * error:.1e} mm {'met' if res.met[tip] else 'not met'}")
    assert hand.within_limits(res.q)


grasp(0.04)
grasp(0.03)
