"""The 3D view (planner.view.scene, planner animate): poses, clearance and data checked against
Pinocchio directly; the HTML rendered in headless Chromium (no errors, the robot drawn,
the arm moving between two slider times); size; the CLI.
"""

import base64
import json
import os
import re
import subprocess
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_report import CHROMIUM, CHROMIUM_FLAGS

from planner import cli
from planner.errors import PlannerError
from planner.model.collision import CollisionModel
from planner.model.robot import load_robot
from planner.options import Options
from planner.problems import load_problem
from planner.solving import solve
from planner.view import page as viewer_page
from planner.view import scene as viewer
from planner.view.geometry import MAX_MESH_TRIANGLES, decimated

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = "ptp-3phase"  # a 30 s plan
# software WebGL in headless Chromium without the deprecation warning of the implicit fallback
VIEW_FLAGS = (*CHROMIUM_FLAGS, "--enable-unsafe-swiftshader")
WINDOW = (1400, 700)
BACKGROUND = np.array([0xF4, 0xF6, 0xF8]) / 255.0  # renderer.setClearColor in viewer.js


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def problem():
    return load_problem(PROBLEM)


@pytest.fixture(scope="module")
def robot(problem):
    return problem.load_robot()


@pytest.fixture(scope="module")
def records(problem):
    return [solve(problem, name) for name in ("rns-3phase", "joint-interp")]


@pytest.fixture(scope="module")
def rw_record(problem):
    return solve(problem, "joint-interp", Options(wheels=True))


@pytest.fixture(scope="module")
def view(records, robot, problem, tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "view.html"
    return viewer.write_view(records, robot, path, title="test view", limits=problem.resolved_limits(robot))


def embedded_data(path: Path) -> dict:
    text = path.read_text()
    m = re.search(r'<script type="application/json" id="view-data">(.*?)</script>', text, flags=re.S)
    assert m, "no view data in the page"
    return json.loads(m.group(1))


def decoded_poses(plan: dict) -> np.ndarray:
    ints = np.frombuffer(base64.b64decode(plan["pose"]), dtype="<i2").astype(float)
    poses = ints.reshape(len(plan["t"]), plan["objects"], 7)
    poses[..., :3] *= plan["pos_unit"]
    poses[..., 3:] *= plan["quat_unit"]
    return poses


# ---------------------------------------------------------------- data, against Pinocchio


def test_frames_every_tenth_of_a_second(records):
    t = np.asarray(records[0]["t"])
    idx = viewer.frame_indices(t, 0.1)
    assert idx[0] == 0 and idx[-1] == len(t) - 1
    assert np.all(np.diff(t[idx]) <= 0.1 + 1e-9) and np.all(np.diff(t[idx]) > 0.05)
    assert len(idx) == pytest.approx(t[-1] / 0.1 + 1, abs=1)


def test_base_position_keeps_the_centre_of_mass_at_the_origin(records, robot):
    rec = records[1]
    q, quat = np.asarray(rec["q"])[::200], np.asarray(rec["base_quat"])[::200]
    pos = viewer.base_positions(robot, q, quat, np.zeros((len(q), robot.nr)))
    data = robot.model.createData()
    for k in range(len(q)):
        com = pin.centerOfMass(robot.model, data, robot.pin_configuration(q[k], quat[k], pos[k]))
        assert np.linalg.norm(com) < 1e-9
    assert np.ptp(pos, axis=0).max() > 1e-3  # the base does move while the arm swings


def test_every_visual_primitive_is_drawn_at_its_pinocchio_placement(view, records, robot):
    """Decoded poses of the page equal oMi(parent joint) * placement of each visual object."""
    data = embedded_data(view)
    geom = pin.buildGeomFromUrdf(robot.model, str(robot.urdf), pin.GeometryType.VISUAL)
    shapes = [s for s in data["shapes"] if s["type"] != "wheel"]
    assert len(shapes) == len(geom.geometryObjects) > 0
    assert [s["type"] for s in data["shapes"]].count("wheel") == robot.nr
    for plan, rec in zip(data["plans"], records):
        poses = decoded_poses(plan)
        t = np.asarray(rec["t"])
        mdata = robot.model.createData()
        for f in (0, len(plan["t"]) // 2, len(plan["t"]) - 1):
            k = int(np.argmin(np.abs(t - plan["t"][f])))
            qk, quat = np.asarray(rec["q"][k]), np.asarray(rec["base_quat"][k])
            base = -pin.centerOfMass(robot.model, mdata, robot.pin_configuration(qk, quat))  # CoM at the origin
            pin.forwardKinematics(robot.model, mdata, robot.pin_configuration(qk, quat, base))
            for m, go in enumerate(geom.geometryObjects):
                want = mdata.oMi[go.parentJoint] * go.placement
                got = poses[f, m]
                assert np.allclose(got[:3], want.translation, atol=2e-4), (plan["planner"], go.name)
                rot = pin.Quaternion(*np.r_[got[6], got[3:6]] / np.linalg.norm(got[3:])).matrix()
                assert np.allclose(rot, want.rotation, atol=1e-3), (plan["planner"], go.name)


def test_side_panel_values(view, records, robot, problem):
    """Clearance per frame is the collision model's, deviation is attitude.deviation_deg's, phases are the record's."""
    from planner.model.attitude import deviation_deg

    data = embedded_data(view)
    cm = CollisionModel(robot, problem.resolved_limits(robot).exclude_pairs)
    assert data["pairs"] == [[p.a, p.b] for p in cm.pairs]
    for plan, rec in zip(data["plans"], records):
        t = np.asarray(rec["t"])
        idx = [int(np.argmin(np.abs(t - x))) for x in plan["t"]]
        dist, pair = cm.clearance(np.asarray(rec["q"])[idx])
        assert np.allclose(plan["clearance"], dist, atol=1e-5) and plan["pair"] == pair.tolist()
        assert min(plan["clearance"]) >= rec["validity"]["min_clearance_m"] - 1e-5  # frames: a subset of samples
        assert np.allclose(plan["dev"], deviation_deg(np.asarray(rec["base_quat"]))[idx], atol=1e-5)
        assert plan["phases"] == rec["phases"] and plan["planner"] == rec["planner"]
    assert any(p["reactionless"] for p in data["plans"][0]["phases"])


def test_wheels_spin_in_rw_mode_only(rw_record, records, robot):
    phi = viewer.wheel_angles(rw_record, robot.nr)
    t = np.asarray(rw_record["t"])
    rate = np.asarray(rw_record["wheel_rate"])
    assert np.abs(phi[-1]).max() > 1.0  # turns
    assert np.allclose(np.gradient(phi, t, axis=0)[1:-1], rate[1:-1], atol=0.05 * np.abs(rate).max())
    assert not viewer.wheel_angles(records[0], robot.nr).any()
    data = viewer.view_data([rw_record], robot, "rw")
    plan = data["plans"][0]
    assert len(plan["wheel_rpm"]) == len(plan["t"])
    wheel_idx = [i for i, s in enumerate(data["shapes"]) if s["type"] == "wheel"]
    quats = decoded_poses(plan)[:, wheel_idx, 3:]
    assert np.abs(np.diff(quats, axis=0)).max() > 0.05  # the markers turn between frames
    assert "wheel_rpm" not in viewer.view_data(records[:1], robot, "ff")["plans"][0]


def test_bad_input_is_refused_and_leaves_no_file(records, robot, tmp_path):
    out = tmp_path / "v.html"
    with pytest.raises(PlannerError, match="no records"):
        viewer.write_view([], robot, out)
    with pytest.raises(PlannerError, match="no trajectory"):
        viewer.write_view([{"planner": "x", "t": [0.0], "q": [[0.0] * robot.n]}], robot, out)
    other = dict(records[0], joint_names=["a"] * robot.n)
    with pytest.raises(PlannerError, match="moves joints"):
        viewer.write_view([other], robot, out)
    assert not list(tmp_path.iterdir())


def test_thirty_second_view_is_small(problem, robot, records, tmp_path):
    """Four planners of a 30 s plan side by side (the report's ptp-3phase view without the NLP) stay under 5 MB."""
    recs = records + [solve(problem, name) for name in ("inverse-jacobian", "transpose-jacobian")]
    assert all(r["t"][-1] >= 30.0 for r in recs)
    path = viewer.write_view(recs, robot, tmp_path / "four.html")
    size = path.stat().st_size
    assert size < 5e6, f"{size / 1e6:.2f} MB"
    assert len(embedded_data(path)["plans"]) == 4


def test_three_js_is_vendored_and_packaged():
    assets = viewer_page.ASSETS
    for name in (*viewer_page.THREE_FILES, "LICENSE", "README.md", "viewer.js", "viewer.css"):
        assert (assets / name).is_file(), name
    revision = viewer_page.THREE_VERSION.split(".")[1]
    assert f'const t="{revision}"' in (assets / "three.core.min.js").read_text()[:400]  # REVISION of the build
    readme = (assets / "README.md").read_text()
    assert viewer_page.THREE_VERSION in readme and "registry.npmjs.org" in readme
    assert "MIT License" in (assets / "LICENSE").read_text()
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["planner.view"]
    for path in assets.iterdir():
        rel = path.relative_to(assets.parent).as_posix()
        assert any(fnmatch(rel, g) for g in globs), f"{rel} is not package data"


def test_page_is_self_contained(view):
    text = view.read_text()
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", text), "the page loads something from the network"
    assert "import" not in re.sub(r"<script type=\"text/plain\".*?</script>", "", text, flags=re.S).split("<body>")[0]


# ---------------------------------------------------------------- in the browser


def _chromium() -> str:
    if not CHROMIUM.is_file():
        msg = f"{CHROMIUM} not found: install Debian's chromium (apt-get install -y chromium)"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(msg)
        pytest.skip(msg)
    return str(CHROMIUM)


def browse(page: Path, tmp: Path, *args: str, fragment: str = "") -> subprocess.CompletedProcess:
    out = subprocess.run(
        [
            _chromium(),
            *VIEW_FLAGS,
            f"--user-data-dir={tmp / 'chromium-profile'}",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            "--virtual-time-budget=5000",
            "--enable-logging=stderr",
            "--v=0",
            *args,
            page.resolve().as_uri() + fragment,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, f"chromium failed ({out.returncode}): {out.stderr[-2000:]}"
    return out


def page_state(page: Path, tmp: Path, fragment: str = "#t=5") -> dict:
    """The rendered DOM's verdict: ready flag, page errors, console errors, viewport rectangles."""
    out = browse(page, tmp, "--dump-dom", fragment=fragment)
    dom = out.stdout
    errors = re.search(r'<pre id="errors"[^>]*>(.*?)</pre>', dom, flags=re.S)
    console = [line for line in out.stderr.splitlines() if "CONSOLE" in line and re.search(r"Uncaught|Error", line)]
    rects = [tuple(int(v) for v in m.split(",")) for m in re.findall(r'data-rect="([\d,\-]+)"', dom)]
    return {
        "ready": 'data-ready="1"' in dom,
        "errors": (errors.group(1).strip() if errors else "") + "".join(console),
        "flagged": "data-errors=" in dom,
        "clock": re.search(r'id="clock">([^<]*)<', dom).group(1) if 'id="clock">' in dom else "",
        "rects": rects,
    }


def screenshot(page: Path, tmp: Path, fragment: str, name: str) -> np.ndarray:
    import matplotlib.image as mpimg

    png = tmp / name
    browse(page, tmp, f"--screenshot={png}", fragment=fragment)
    return mpimg.imread(png)[..., :3]


def test_view_renders_without_errors(view, tmp_path):
    state = page_state(view, tmp_path, "#t=5")
    assert state["ready"], "the page never drew its first frame"
    assert not state["flagged"] and not state["errors"], state["errors"]
    assert state["clock"].startswith("t = 5.00 s"), state["clock"]  # the fragment set the slider and paused
    assert len(state["rects"]) == 2


def test_error_check_sees_a_broken_page(view, tmp_path):
    """The check above can fail: a page whose script throws is reported."""
    broken = tmp_path / "broken.html"
    broken.write_text(view.read_text().replace("const PLANS = DATA.plans;", "const PLANS = DATA.plans; null.x;"))
    state = page_state(broken, tmp_path)
    assert state["flagged"] and "TypeError" in state["errors"]
    assert not state["ready"]


def _robot_pixels(img: np.ndarray, rect) -> int:
    x, y, w, h = rect
    crop = img[y : y + h, x : x + w]
    coloured = crop.max(axis=-1) - crop.min(axis=-1) > 0.2  # the arm's links; the base is a pale grey
    return int(coloured.sum())


def test_canvas_shows_the_robot_and_the_arm_moves(view, tmp_path):
    rects = page_state(view, tmp_path, "#t=2")["rects"]
    early = screenshot(view, tmp_path, "#t=2", "early.png")
    again = screenshot(view, tmp_path, "#t=2", "again.png")
    late = screenshot(view, tmp_path, "#t=15", "late.png")
    assert early.shape[:2] == (WINDOW[1], WINDOW[0])
    for rect in rects:
        x, y, w, h = rect
        assert w > 100 and h > 100, rect
        assert _robot_pixels(early, rect) > 0.01 * w * h, f"viewport {rect}: hardly any robot pixels"
        off = np.abs(early[y : y + h, x : x + w] - BACKGROUND).max(axis=-1) > 0.05
        assert off.mean() > 0.02  # not a blank canvas
        same = np.abs(early[y : y + h, x : x + w] - again[y : y + h, x : x + w]).max(axis=-1) > 0.1
        moved = np.abs(early[y : y + h, x : x + w] - late[y : y + h, x : x + w]).max(axis=-1) > 0.1
        assert same.sum() < 50, "two renders of one time differ: the comparison below would mean nothing"
        assert moved.sum() > 0.01 * w * h, f"viewport {rect}: the arm did not move between t = 2 s and 15 s"


# ---------------------------------------------------------------- planner animate


def test_animate_writes_both_planners(tmp_path, capsys):
    out = tmp_path / "X.html"
    rc = cli.main(["animate", PROBLEM, "--planner", "rns-3phase", "--planner", "joint-interp", "--out", str(out)])
    assert rc == 0
    assert [p["planner"] for p in embedded_data(out)["plans"]] == ["rns-3phase", "joint-interp"]
    assert f"wrote {out}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.html"]  # no temporary left


@pytest.mark.parametrize(
    "args, message",
    [
        (["--planner", "rns-3phase", "--planner", "no-such-planner"], "unknown planner 'no-such-planner'"),
        (["--planner", "rns-deploy"], "does not apply"),
        (["--planner", "joint-interp", "--planner", "joint-interp"], "more than once"),
    ],
)
def test_animate_bad_input_one_line_exit_2_no_file(tmp_path, capsys, args, message):
    out = tmp_path / "X.html"
    rc = cli.main(["animate", PROBLEM, *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not list(tmp_path.iterdir())


def test_animate_refuses_other_file_types(tmp_path, capsys):
    assert cli.main(["animate", PROBLEM, "--out", str(tmp_path / "X.json")]) == 2
    assert "expected an .html file name" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------- meshes


def _binary_stl(path: Path, size: float) -> None:
    """A cube of edge ``size`` [m] with a corner at the origin, as a binary STL."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float) * size
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    data = bytearray(80) + len(faces).to_bytes(4, "little")
    for face in faces:
        data += np.zeros(3, "<f4").tobytes() + corners[list(face)].astype("<f4").tobytes() + bytes(2)
    path.write_bytes(bytes(data))


def _with_mesh(robot_urdf: Path, tmp: Path, link: str) -> Path:
    """The robot's URDF with a red STL cube (a relative mesh path) on ``link``."""
    _binary_stl(tmp / "cube.stl", 0.5)
    text = robot_urdf.read_text()
    start = text.index(f'<link name="{link}"')
    end = text.index(">", start) + 1
    visual = (
        '<visual><origin xyz="0 0 0.2"/><geometry><mesh filename="cube.stl"/></geometry>'
        '<material name="red"><color rgba="1 0 0 1"/></material></visual>'
    )
    path = tmp / "meshed.urdf"
    path.write_text(text[:end] + visual + text[end:])
    return path


def _red_pixels(img: np.ndarray) -> int:
    return int(((img[..., 0] > 0.35) & (img[..., 1] < 0.12) & (img[..., 2] < 0.12)).sum())


def test_a_urdf_with_an_stl_mesh_draws_the_mesh(records, robot, tmp_path):
    """A mesh visual (an STL file beside the URDF, by relative path) is drawn in its own
    colour where Pinocchio places it: the red pixels of the page with the mesh and without."""
    meshed = load_robot(_with_mesh(robot.urdf, tmp_path, "link2"))
    shapes = embedded_data(viewer.write_view(records[:1], meshed, tmp_path / "mesh.html"))["shapes"]
    (mesh,) = [s for s in shapes if s["type"] == "mesh"]
    vertices = np.frombuffer(base64.b64decode(mesh["positions"]), dtype="<f4").reshape(-1, 3)
    assert mesh["link"] == "link2" and mesh["color"] == [1.0, 0.0, 0.0, 1.0]
    assert np.allclose(np.sort(np.unique(vertices.round(6))), [0.0, 0.5])  # the file's cube, unscaled
    viewer.write_view(records[:1], robot, tmp_path / "plain.html")
    with_mesh = _red_pixels(screenshot(tmp_path / "mesh.html", tmp_path, "#t=0", "mesh.png"))
    without = _red_pixels(screenshot(tmp_path / "plain.html", tmp_path, "#t=0", "plain.png"))
    assert with_mesh > without + 500, (with_mesh, without)


def test_the_bases_material_colour_is_drawn(records, robot, tmp_path):
    """A ``<material>`` colour on the base's visual is the base shape's colour on the page
    (the default grey is left to the page's own material)."""
    text = robot.urdf.read_text()
    plain = '<visual><geometry><box size="2.5 2.5 2.0"/></geometry></visual>'
    assert text.count(plain) == 1
    gold = plain.replace("</geometry>", '</geometry><material name="gold"><color rgba="0.8 0.6 0.1 1"/></material>')
    path = tmp_path / "gold.urdf"
    path.write_text(text.replace(plain, gold))
    data = embedded_data(viewer.write_view(records[:1], load_robot(path), tmp_path / "gold.html"))
    base = [sh for sh in data["shapes"] if sh["link"] == "base_link" and sh["type"] == "box"]
    assert [sh["color"] for sh in base] == [[0.8, 0.6, 0.1, 1.0]]
    grey = embedded_data(viewer.write_view(records[:1], robot, tmp_path / "grey.html"))
    assert [sh["color"] for sh in grey["shapes"] if sh["link"] == "base_link" and sh["type"] == "box"] == [None]


def test_a_fine_mesh_is_decimated_to_the_page_budget():
    """Vertex clustering keeps a 57k-triangle unit sphere under the budget and on its surface."""
    u, v = np.meshgrid(np.linspace(0, np.pi, 120), np.linspace(0, 2 * np.pi, 240), indexing="ij")
    vertices = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], -1).reshape(-1, 3)
    grid = np.arange(vertices.shape[0]).reshape(120, 240)
    tris = [grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:]], [grid[:-1, :-1], grid[1:, 1:], grid[:-1, 1:]]
    triangles = np.concatenate([np.stack(t, -1).reshape(-1, 3) for t in tris])
    merged, kept = decimated(vertices, triangles, MAX_MESH_TRIANGLES)
    assert len(triangles) > 50_000 and 500 < len(kept) <= MAX_MESH_TRIANGLES
    assert np.abs(np.linalg.norm(merged, axis=1) - 1.0).max() < 0.01
    assert kept.max() < len(merged)
