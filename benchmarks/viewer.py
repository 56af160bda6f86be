"""3D view of a 30 s plan: file size (target < 5 MB) and open time in headless Chromium (target < 2 s).

The view is ptp-3phase (30 s) with the given planners side by side (default rns-3phase,
joint-interp and nlp-3phase, the README's still). Times, median of ``--repeats``:

* ``write``: ``planner.view.scene.write_view`` (Pinocchio poses, clearance, HTML), Python;
* ``first frame``: the page's own ``performance.now()`` when its first frame is drawn
  (``data-open-ms``: from navigation start, through parsing the file, loading three.js,
  decoding the poses and building the scene), read from ``--dump-dom`` of a headless
  Chromium run with the flags of tests/test_viewer.py;
* ``chromium run``: wall time of that whole Chromium process (start-up, load, dump, exit),
  and of the same run on an empty page, whose difference is what the view costs.

``--mesh-triangles N`` draws the robot with an STL sphere of about N triangles on every arm
link (the mesh a real arm's URDF ships; the view decimates each above its budget), to measure
the page of a meshed robot.

    python benchmarks/viewer.py [--planner NAME ...] [--repeats 5] [--mesh-triangles N]
"""

import argparse
import math
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_viewer import VIEW_FLAGS  # noqa: E402

from planner.model.robot import load_robot  # noqa: E402
from planner.problems import load_problem  # noqa: E402
from planner.solving import solve  # noqa: E402
from planner.view.scene import write_view  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
SIZE_TARGET = 5e6
OPEN_TARGET_S = 2.0


def chromium_run(url: str, profile: Path) -> tuple[float, str]:
    """Wall time [s] and DOM of one headless Chromium ``--dump-dom`` of ``url``."""
    t0 = time.perf_counter()
    out = subprocess.run(
        [CHROMIUM, *VIEW_FLAGS, f"--user-data-dir={profile}", "--window-size=1400,800", "--dump-dom", url],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return time.perf_counter() - t0, out.stdout


def sphere_stl(path: Path, triangles: int, radius: float = 0.1) -> None:
    """A UV sphere of about ``triangles`` triangles [m], as a binary STL."""
    rings = max(3, int(math.sqrt(triangles / 2)))
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, 2 * rings + 1)
    point = radius * np.stack(
        [
            np.outer(np.sin(theta), np.cos(phi)),
            np.outer(np.sin(theta), np.sin(phi)),
            np.outer(np.cos(theta), 0 * phi + 1),
        ],
        axis=-1,
    )
    faces = []
    for i in range(rings):
        for j in range(2 * rings):
            a, b, c, d = point[i, j], point[i + 1, j], point[i + 1, j + 1], point[i, j + 1]
            faces += [(a, b, c), (a, c, d)]
    data = bytearray(80) + len(faces).to_bytes(4, "little")
    for face in faces:
        data += np.zeros(3, "<f4").tobytes() + np.array(face, dtype="<f4").tobytes() + bytes(2)
    path.write_bytes(bytes(data))


def meshed_robot(robot, tmp: Path, triangles: int):
    """The robot with an STL sphere visual of ``triangles`` triangles on every arm link."""
    sphere_stl(tmp / "sphere.stl", triangles)
    text = robot.urdf.read_text()
    visual = '<visual><geometry><mesh filename="sphere.stl"/></geometry></visual>'
    for joint in robot.arm_joints:
        child = re.search(rf'<joint name="{joint}".*?<child link="([^"]+)"', text, re.S).group(1)
        start = text.index(f'<link name="{child}"')
        end = text.index(">", start) + 1
        text = text[:end] + visual + text[end:]
    path = tmp / "meshed.urdf"
    path.write_text(text)
    return load_robot(path)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", action="append", help="planners side by side (repeatable)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--mesh-triangles", type=int, default=0, help="an STL sphere on every arm link")
    args = parser.parse_args()
    names = args.planner or ["rns-3phase", "joint-interp", "nlp-3phase"]
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    records = [solve(problem, name) for name in names]
    tmp = Path(tempfile.mkdtemp(prefix="viewer-bench-"))
    if args.mesh_triangles:
        robot = meshed_robot(robot, tmp, args.mesh_triangles)
    path, writes = tmp / "view.html", []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        write_view(records, robot, path, title="benchmark", limits=problem.resolved_limits(robot))
        writes.append(time.perf_counter() - t0)
    size = path.stat().st_size
    empty = tmp / "empty.html"
    empty.write_text("<!DOCTYPE html><html><body>empty</body></html>")
    first, walls, base = [], [], []
    for _ in range(args.repeats):
        wall, dom = chromium_run(path.as_uri() + "#t=0", tmp / "profile")
        ready = re.search(r'data-open-ms="([\d.]+)"', dom)
        if not ready or "data-errors=" in dom:
            raise SystemExit(f"the view did not open cleanly: {dom[:300]}")
        first.append(float(ready.group(1)) / 1e3)
        walls.append(wall)
        base.append(chromium_run(empty.as_uri(), tmp / "profile")[0])
    med = statistics.median
    print(
        f"ptp-3phase, {', '.join(names)} ({records[0]['t'][-1]:g} s, {len(records)} plans"
        f"{f', a {args.mesh_triangles}-triangle mesh on each arm link' if args.mesh_triangles else ''}): "
        f"{size / 1e6:.2f} MB (target < {SIZE_TARGET / 1e6:g} MB: {'met' if size < SIZE_TARGET else 'NOT met'}); "
        f"write {med(writes):.2f} s; first frame {med(first):.3f} s after navigation start "
        f"(target < {OPEN_TARGET_S:g} s: {'met' if med(first) < OPEN_TARGET_S else 'NOT met'}); "
        f"chromium run {med(walls):.2f} s vs {med(base):.2f} s on an empty page (median of {args.repeats})"
    )


if __name__ == "__main__":
    main()
