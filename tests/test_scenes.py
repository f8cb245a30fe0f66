"""Pictures of the default job, the Panda and the box grasp: live and in a real browser."""

import base64
import re
import signal
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from PIL import Image

import robots
import statics
from robots.closing import close_hand
from statics.cli.main import main
from statics.geometry import RigidObject
from statics.pictures.scenes import EXTERNAL_FORCE_COLOR, budget_scene, grasp_scene
from statics.pictures.viz import Scene, live_viewer, screenshot, utilisation_color

RENDER_LIMIT_S = 60.0
LABEL_RGB = (255, 250, 205)  # the labels' background (the page's overlay CSS)
WHITE = 0.99


def hue_counts(png) -> dict[str, int]:
    """Pixel counts of the picture's distinctive hues (shading and blending keep hue)."""
    hsv = np.asarray(Image.open(png).convert("HSV"), dtype=float) / 255.0
    hue, saturation, value = 360.0 * hsv[..., 0], hsv[..., 1], hsv[..., 2]
    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0
    vivid = (saturation > 0.6) & (value > 0.3)
    return {
        "red": int(np.count_nonzero(((hue < 8) | (hue > 352)) & vivid)),
        "magenta": int(np.count_nonzero((abs(hue - 320) < 12) & vivid)),
        "cone": int(np.count_nonzero((abs(hue - 215) < 12) & (saturation > 0.15))),
        "background": int(np.count_nonzero(np.all(rgb > WHITE, axis=-1))),
        "label": int(
            np.count_nonzero(
                np.all(np.asarray(Image.open(png).convert("RGB")) == LABEL_RGB, axis=-1)
            )
        ),
    }


def border_is_background(png, width: int = 2) -> bool:
    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0
    border = np.concatenate(
        [rgb[:width].reshape(-1, 3), rgb[-width:].reshape(-1, 3),
         rgb[:, :width].reshape(-1, 3), rgb[:, -width:].reshape(-1, 3)]
    )  # fmt: skip
    return bool(np.all(border > WHITE))


def urls(text: str) -> set[str]:
    return set(re.findall(r"https?://[^\s\"'<>)]+", text))


def commands(page: str) -> list[dict]:
    """The scene commands a meshcat page replays, decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


@pytest.fixture(scope="module")
def default_budget(assemblies):
    asm = assemblies["ur5_allegro"]
    return asm, statics.torque_budget(asm, asm.q_grasp, object_mass=0.3)


@pytest.fixture(scope="module")
def pictures(default_budget, tmp_path_factory):
    """The default job's pages, each rendered once: hand framing, hand alone, robot framing."""
    asm, budget = default_budget
    folder = tmp_path_factory.mktemp("pictures")
    hand = budget_scene(asm, budget)
    paths = {"hand": hand.save_html(folder / "hand.html")}
    for g in asm.visual_model.geometryObjects:  # the same view with the arm hidden
        if g.name not in hand.hand:
            hand.viewer[f"robot/visuals/{g.name}"].set_property("visible", False)
    paths["hand alone"] = hand.save_html(folder / "hand_alone.html")
    paths["robot"] = budget_scene(asm, budget, camera="robot").save_html(folder / "robot.html")
    return paths


@pytest.fixture(scope="module")
def screenshots(pictures):
    shots = {}
    for name, html in pictures.items():
        png = html.with_suffix(".png")
        assert screenshot(html, png) < RENDER_LIMIT_S
        shots[name] = png
    return shots


def test_default_snapshot_is_small_self_contained_and_labelled(default_budget, pictures):
    asm, budget = default_budget
    text = pictures["hand"].read_text()
    assert pictures["hand"].stat().st_size < 5e6  # 11.7 MB with Collada text meshes
    assert urls(text) <= {"http://www.w3.org/1999/xhtml"}
    legend = text[text.index('<div id="legend">') : text.index('<div class="label')]
    assert "mm per N" in legend and "m/N" not in legend
    for c in budget.contacts:
        assert f'data-node="{c.name}"' in text
    # Forces in the cones of mu/2 (S = 2): the index finger at 50 % of the true friction.
    assert "index: 0.57 N, friction 50 %" in text and "middle: unloaded, 0 N" in text
    assert ".dg { display: none" in text  # meshcat's control bar hidden
    # Each mesh is sent once, packed: as many mesh objects as visual geometries.
    meshes = [m for m in commands(text) if m["type"] == "set_object" and "/visuals/" in m["path"]]
    assert len(meshes) == len(asm.visual_model.geometryObjects)


def test_full_meshes_are_float32_and_larger(default_budget, pictures, tmp_path):
    asm, budget = default_budget
    full = budget_scene(asm, budget, full_meshes=True).save_html(tmp_path / "full.html")
    assert full.stat().st_size > 1.4 * pictures["hand"].stat().st_size
    mesh = next(
        m for m in commands(full.read_text()) if m["path"].endswith("/visuals/forearm_link_0")
    )
    assert (
        mesh["object"]["geometries"][0]["data"]["attributes"]["position"]["type"] == "Float32Array"
    )


@pytest.mark.browser
def test_robot_camera_shows_the_whole_robot(screenshots):
    assert border_is_background(screenshots["robot"])
    seen = hue_counts(screenshots["robot"])
    assert seen["background"] < 0.9 * 1024 * 768  # and the robot is in the picture


@pytest.mark.browser
def test_hand_camera_shows_the_whole_hand_and_object(screenshots):
    assert border_is_background(screenshots["hand alone"])
    assert not border_is_background(screenshots["hand"])  # the arm leaves the frame
    alone = hue_counts(screenshots["hand alone"])
    assert alone["background"] < 0.8 * 1024 * 768  # a hand that fills the picture


@pytest.mark.browser
def test_default_job_shows_arrows_cones_labels_and_legend(default_budget, screenshots, tmp_path):
    asm, budget = default_budget
    # Control: the same robot colours and object, without contacts, cones, arrows or labels.
    bare = Scene()
    colors = {n: utilisation_color(u) for n, u in zip(budget.joint_names, budget.utilisation)}
    bare.add_robot(asm.model, asm.visual_model, budget.q, link_colors=colors)
    bare.add_object("object", "sphere", budget.held.wMo, size=budget.held.shape.radius)
    bare.frame([budget.held.wMo.translation], view_direction=(1.0, -1.0, 0.5))
    screenshot(bare.save_html(tmp_path / "bare.html"), tmp_path / "bare.png")
    seen, control = hue_counts(screenshots["hand"]), hue_counts(tmp_path / "bare.png")
    assert 0.05 < seen["background"] / (1024 * 768) < 0.95, seen  # not blank
    # Two fingers use all their friction (red arrows); gravity is the magenta arrow.
    assert seen["red"] > 100 and seen["red"] > 5 * control["red"], (seen, control)
    assert seen["magenta"] > 100 and seen["magenta"] > 5 * control["magenta"], (seen, control)
    assert seen["cone"] > 1000 and seen["cone"] > 5 * control["cone"], (seen, control)
    # Four labels of about 150 x 20 pixels; none in the control.
    assert seen["label"] > 4 * 1500 and control["label"] == 0, (seen, control)


@pytest.fixture
def meshcat_server():
    """A real meshcat server on free local ports, stopped after the test."""
    with live_viewer() as viewer:
        yield viewer


def test_live_viewer_update_moves_the_robot_without_resending_meshes(
    default_budget, meshcat_server
):
    asm, budget = default_budget
    sent = []
    send = meshcat_server.window.send
    meshcat_server.window.send = lambda c: (sent.append(c.lower()), send(c))
    scene = budget_scene(asm, budget, viewer=meshcat_server)
    assert scene.show() == meshcat_server.url()
    first = [m["path"] for m in sent if m["type"] == "set_object" and "/visuals/" in m["path"]]
    assert len(first) == len(asm.visual_model.geometryObjects)

    q = budget.q.copy()
    q[0] += 0.4  # shoulder pan: the whole arm, hand and object swing round
    second = statics.torque_budget(asm, q, object_mass=0.5)
    sent.clear()
    scene.update(second)
    assert not [m for m in sent if m["type"] == "set_object" and "/visuals/" in m["path"]]
    assert any(m["type"] == "set_object" and "/forces/" in m["path"] for m in sent)

    # Read the server's scene back: the meshes sit at the new placements.
    data, gdata = asm.model.createData(), asm.visual_model.createData()
    pin.updateGeometryPlacements(asm.model, data, asm.visual_model, gdata, q)
    tree = {}
    for m in commands(meshcat_server.static_html()):
        if m["type"] == "set_transform":
            tree[m["path"]] = np.array(m["matrix"]).reshape(4, 4).T
    for g, wMg in zip(asm.visual_model.geometryObjects, gdata.oMg):
        np.testing.assert_allclose(
            tree[f"/meshcat/robot/visuals/{g.name}"], wMg.homogeneous, atol=1e-6
        )


def test_link_contacts_are_drawn_as_warnings(assemblies):
    asm = assemblies["ur5_allegro"]
    centre = asm.place_object(asm.q_grasp).wMo
    obj = RigidObject.parse("sphere:0.06", mass=0.3).moved_to(centre)
    closing = close_hand(asm, obj)
    assert closing.detection.link_contacts  # this ball touches a proximal link
    budget = statics.torque_budget(asm, closing.q, closing.held, object_mass=0.3)
    scene = budget_scene(asm, budget, obj, link_contacts=closing.detection.link_contacts)
    tree = scene.window.tree["meshcat"]
    links = [c.link for c in closing.detection.link_contacts]
    assert sorted(tree["markers"]["link"]) == sorted(links)
    text = scene.to_html()
    assert all(f"{link}: touches, not in budget" in text for link in links)
    assert 'class="label warning"' in text
    scene.update(budget)  # the same budget without link contacts: the warnings go
    assert 'class="label warning"' not in scene.to_html()
    assert "link" not in scene.window.tree["meshcat"]["markers"]


@pytest.mark.parametrize("name", robots.available())
def test_budget_scene_for_every_robot(assemblies, name, tmp_path):
    asm = assemblies[name]
    budget = statics.torque_budget(asm, asm.q_grasp, object_mass=0.2)
    scene = budget_scene(asm, budget)
    path = scene.save_html(tmp_path / f"{name}.html")
    text = path.read_text()
    # The SO-101's and G1's meshes are finer: their snapshots are larger than 5 MB.
    limit = 5e6 if name in ("panda", "allegro", "ur5_allegro") else 2e7
    assert 5e5 < path.stat().st_size < limit and urls(text) <= {"http://www.w3.org/1999/xhtml"}
    tree = scene.window.tree["meshcat"]
    names = sorted(c.name for c in budget.contacts)
    assert sorted(tree["cones"]) == names
    assert sorted(tree["labels"]) == names
    loaded = sorted(c.name for c in budget.contacts if c.force[2 if c.force.size > 1 else 0] > 1e-6)
    assert sorted(tree["forces"]) == sorted([*loaded, "external"])
    assert budget.status.name in text


@pytest.mark.browser
def test_box_grasp_scene_draws_both_cones_and_the_weight(tmp_path):
    grasp = statics.Grasp.from_points_normals(
        [[0, -0.05, 0], [0, 0.05, 0]], [[0, 1, 0], [0, -1, 0]], "soft", 0.5, 0.005
    )
    forces = statics.contact_forces(grasp, statics.gravity_wrench(0.5, np.eye(3)))
    scene = grasp_scene(forces, "box", np.full(3, 0.1))
    tree = scene.window.tree["meshcat"]
    assert len(tree["cones"]) == 2 and "external" in tree["forces"]
    path = scene.save_html(tmp_path / "box.html")
    text = path.read_text()
    legend = text[text.index('<div id="legend">') : text.index('<div class="label')]
    assert "mm per N" in legend and "joint torque" not in legend
    screenshot(path, tmp_path / "box.png")
    seen = hue_counts(tmp_path / "box.png")
    assert seen["magenta"] > 50 and seen["cone"] > 500 and seen["red"] > 50, seen
    assert seen["label"] > 2 * 1000, seen
    assert EXTERNAL_FORCE_COLOR == (0.9, 0.0, 0.6)


def test_cli_writes_the_pictures(tmp_path, capsys):
    html = tmp_path / "b.html"
    assert main(["budget", "--robot", "panda", "--camera", "robot", "--html", str(html)]) == 0
    assert 1e6 < html.stat().st_size < 5e6
    assert main(["show", "--html", str(tmp_path / "s.html")]) == 0
    out = capsys.readouterr().out
    assert "OPTIMAL" in out and (tmp_path / "s.html").is_file()


def test_cli_serve_prints_the_url_and_stops_on_ctrl_c():
    process = subprocess.Popen(
        [sys.executable, "-m", "statics", "show", "--serve", "--html", "/dev/null"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        for line in process.stdout:
            if line.startswith("Live viewer at http://127.0.0.1:"):
                break
        else:
            pytest.fail("no viewer URL printed")
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=30) == 0
        assert "Stopped the viewer." in process.stdout.read()
    finally:
        process.kill()
