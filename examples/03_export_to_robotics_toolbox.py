"""Export an identification to other tools: a Robotics Toolbox for Python snippet, and
the same table as Markdown. The snippet is printed; with ``--run`` it is executed
(needs ``roboticstoolbox-python``) and its forward kinematics compared with dhscope's.

Run: ``python examples/03_export_to_robotics_toolbox.py [--run]``
"""

from __future__ import annotations

import sys

import numpy as np

from dhscope import end_pose, identify_recording, load_robot, simulate
from dhscope.identify.forms.export import rtb_snippet, table_markdown


def main(run: bool) -> None:
    ident = identify_recording(simulate(load_robot("ur3"), seed=3), robot="ur3")
    print(table_markdown(ident.table))
    code = rtb_snippet(ident.table, name="ur3_identified")
    print(code)
    if not run:
        return
    scope: dict[str, object] = {}
    exec(code, scope)  # the snippet binds `robot`, a roboticstoolbox DHRobot
    robot = scope["robot"]
    q = np.deg2rad([10.0, -40.0, 60.0, 15.0, 80.0, -30.0])
    theirs = np.asarray(robot.fkine(q).A)  # type: ignore[attr-defined]
    ours = end_pose(ident.table, q)
    print(f"Robotics Toolbox vs dhscope end pose: {np.abs(theirs - ours).max():.2e} (max abs)")


if __name__ == "__main__":
    main("--run" in sys.argv[1:])
