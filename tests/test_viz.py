"""Meshcat grasp pictures: scene commands, self-contained HTML, headless rendering."""

import importlib
import re

import example_robot_data
import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from meshcat.servers.tree import find_node
from PIL import Image
from pinocchio.visualize import MeshcatVisualizer

from statics.exceptions import (
    BrowserNotFoundError,
    InvalidValueError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
)
from statics.pictures import viz
from statics.pictures.meshes import shaded_mesh
from statics.pictures.viz import (
    GROUPS,
    NEUTRAL_BELOW,
    NEUTRAL_COLOR,
    InProcessWindow,
    Scene,
    live_viewer,
    screenshot,
    utilisation_color,
)

RADIUS = 0.035  # ball [m]
MU, HEIGHT, EDGES = 0.5, 0.028, 6
FORCE_SCALE = 0.006  # [m/N]
ARROW_COLOR = (0.9, 0.0, 0.6)  # magenta, hue 320 deg
CONE_COLOR = (0.1, 0.45, 1.0)  # blue, hue 215 deg
RENDER_LIMIT_S = 60.0


def command(scene: Scene, path: str) -> dict:
    """The recorded set_object message at a meshcat path, decoded."""
    node = find_node(scene.window.tree, [p for p in path.split("/") if p])
    return umsgpack.unpackb(node.object)


def transform(scene: Scene, path: str) -> np.ndarray:
    node = find_node(scene.window.tree, [p for p in path.split("/") if p])
    return np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T


def vertices(message: dict) -> np.ndarray:
    position = message["object"]["geometries"][0]["data"]["attributes"]["position"]
    return np.frombuffer(position["array"].data, dtype=np.float32).reshape(-1, 3)


def properties(scene: Scene, path: str) -> dict:
    node = find_node(scene.window.tree, [p for p in path.split("/") if p])
    return {m["property"]: m["value"] for m in map(umsgpack.unpackb, node.properties)}


@pytest.fixture(scope="module")
def panda():
    return example_robot_data.load("panda")


def grasp_scene(panda, cones: bool = True, arrows: bool = True) -> Scene:
    """Panda at its reference configuration, fingers on a ball, two contacts."""
    model = panda.model
    q = panda.q0.copy()
    q[7:9] = RADIUS  # each finger RADIUS from the hand's mid-plane
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    wMtcp = data.oMf[model.getFrameId("panda_hand_tcp")]
    centre, closing = wMtcp.translation, wMtcp.rotation[:, 1]
    utilisation = np.linspace(0.0, 1.0, 7)
    colors = {f"panda_joint{j + 1}": utilisation_color(u) for j, u in enumerate(utilisation)}

    scene = Scene()
    scene.add_robot(model, panda.visual_model, q, link_colors=colors)
    scene.add_object("ball", "sphere", pin.SE3(np.eye(3), centre), size=RADIUS)
    x = wMtcp.rotation[:, 2]  # approach axis, tangent to the ball at both contacts
    for k, side in enumerate([1.0, -1.0]):
        z = -side * closing  # inward normal
        wMc = pin.SE3(np.column_stack([x, np.cross(z, x), z]), centre + side * RADIUS * closing)
        scene.add_contact_frame(f"c{k}", wMc, 0.02)
        if cones:
            scene.add_friction_cone(f"c{k}", wMc, MU, HEIGHT, EDGES, color=CONE_COLOR)
        if arrows:
            force = 4.0 * z + np.array([0.0, 0.0, 1.0])  # squeeze plus half the weight
            scene.add_force_arrow(f"c{k}", wMc.translation, force, FORCE_SCALE, ARROW_COLOR)
    scene.set_legend([(f"u = {u:.1f}", utilisation_color(u)) for u in (0.0, 0.5, 1.0)], "torque")
    return scene


def hue_counts(png) -> dict[str, int]:
    """Pixel counts by hue (shading and blending keep hue), and of the white background."""
    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0
    hsv = np.asarray(Image.open(png).convert("HSV"), dtype=float) / 255.0
    hue, saturation = 360.0 * hsv[..., 0], hsv[..., 1]
    return {
        "arrow": int(np.count_nonzero((abs(hue - 320) < 15) & (saturation > 0.4))),
        "cone": int(np.count_nonzero((abs(hue - 215) < 12) & (saturation > 0.15))),
        "red link": int(np.count_nonzero(((hue < 8) | (hue > 352)) & (saturation > 0.6))),
        "background": int(np.count_nonzero(np.all(rgb > 0.99, axis=-1))),
    }


def test_utilisation_color_is_neutral_until_the_threshold_then_saturates():
    assert utilisation_color(0.0) == utilisation_color(NEUTRAL_BELOW) == NEUTRAL_COLOR
    np.testing.assert_allclose(utilisation_color(0.65), (1.0, 0.72, 0.0))
    np.testing.assert_allclose(utilisation_color(1.0), (0.9, 0.0, 0.0))
    # Halfway from 65 % to 100 %: halfway from amber to red, channel by channel.
    np.testing.assert_allclose(utilisation_color(0.825), (0.95, 0.36, 0.0))
    assert utilisation_color(-3.0) == utilisation_color(0.0)
    assert utilisation_color(7.0) == utilisation_color(1.0)
    assert utilisation_color(0.1, neutral=(0.1, 0.2, 0.3)) == (0.1, 0.2, 0.3)
    chroma = [max(c) - min(c) for c in map(utilisation_color, np.linspace(0.3, 0.65, 8))]
    assert chroma[0] < 0.05 and np.all(np.diff(chroma) > 0)  # saturates towards the limit
    assert all(max(c) - min(c) >= 0.9 for c in map(utilisation_color, np.linspace(0.65, 1, 8)))
    with pytest.raises(NonFiniteError):
        utilisation_color(float("nan"))


def test_in_process_html_equals_meshcat_server_html():
    """The same commands give the page meshcat's own server gives, byte for byte."""
    box = mg.Mesh(mg.Box([0.1, 0.2, 0.3]), mg.MeshPhongMaterial(color=0xFF0000))
    ball = mg.Mesh(mg.Sphere(0.1), mg.MeshPhongMaterial(color=0x00FF00, opacity=0.5))
    with live_viewer() as server:
        local = meshcat.Visualizer(window=InProcessWindow())
        for vis in (server, local):
            vis["a/box"].set_object(box)
            vis["a/box"].set_transform(np.diag([1.0, 1.0, 1.0, 1.0]) + np.eye(4, k=3))
            vis["a/box"].set_property("visible", False)
            vis["b/ball"].set_object(ball)
            vis["b"].delete()
            vis["/Grid"].set_property("visible", False)
        html = local.static_html()
        assert html == server.static_html()
    # box: object, property and transform; ball deleted; grid: property.
    assert html.count('fetch("data:application/octet-binary;base64,') == 4


def test_live_viewer_stops_its_server_even_when_the_block_raises():
    with pytest.raises(RuntimeError, match="inside the block"):
        with live_viewer() as viewer:
            process = viewer.window.server_proc
            assert viewer.url().startswith("http://127.0.0.1:")
            assert process.poll() is None  # running
            raise RuntimeError("inside the block")
    assert process.poll() is not None  # stopped and reaped


def test_viz_re_exports_each_name_from_the_module_of_its_concept():
    homes = {
        "colors": ["Color", "NEUTRAL_BELOW", "NEUTRAL_COLOR", "utilisation_color"],
        "scene": ["CAMERA_FOV_DEG", "GROUPS", "Scene"],
        "screenshot": ["screenshot"],
        "window": ["InProcessWindow", "live_viewer"],
    }
    assert sorted(viz.__all__) == sorted(name for names in homes.values() for name in names)
    for home, names in homes.items():
        module = importlib.import_module(f"statics.pictures.{home}")
        assert all(getattr(viz, name) is getattr(module, name) for name in names), home


def test_friction_cone_opens_into_the_object_along_contact_z():
    R = pin.rpy.rpyToMatrix(0.3, -0.5, 1.2)
    wMc = pin.SE3(R, np.array([0.1, -0.2, 0.3]))
    scene = Scene()
    scene.add_friction_cone("c", wMc, MU, HEIGHT, polyhedral_edges=EDGES, gamma=0.004)
    H = transform(scene, "/meshcat/cones/c")
    np.testing.assert_allclose(H, wMc.homogeneous, atol=1e-12)
    for part, sides in (("exact", 48), ("polyhedral", EDGES)):
        local = vertices(command(scene, f"/meshcat/cones/c/{part}"))
        assert local.shape == (sides + 1, 3)
        world = local @ R.T + wMc.translation
        np.testing.assert_allclose(world[0], wMc.translation, atol=1e-6)  # apex at contact
        ray = world[1:] - wMc.translation
        cos = ray @ R[:, 2] / np.linalg.norm(ray, axis=1)
        np.testing.assert_allclose(cos, 1.0 / np.hypot(1.0, MU), atol=1e-6)  # half-angle atan mu
        np.testing.assert_allclose(ray @ R[:, 2], HEIGHT, atol=1e-6)  # opens along +z_c
    edges = vertices(command(scene, "/meshcat/cones/c/polyhedral"))[1:]
    angles = np.arctan2(edges[:, 1], edges[:, 0]) % (2 * np.pi)
    np.testing.assert_allclose(angles, 2 * np.pi * np.arange(EDGES) / EDGES, atol=1e-6)
    material = command(scene, "/meshcat/cones/c/exact")["object"]["materials"][0]
    assert material["transparent"] and material["opacity"] == pytest.approx(0.35)
    torsion = command(scene, "/meshcat/cones/c/torsion")["object"]["geometries"][0]
    assert torsion["radiusTop"] == torsion["radiusBottom"] == pytest.approx(0.004)


def test_force_and_torque_arrows_end_where_they_should():
    origin, force, scale = np.array([0.2, 0.1, 0.5]), np.array([1.0, -2.0, 3.0]), 0.01
    scene = Scene()
    scene.add_force_arrow("f", origin, force, scale, radius=0.002)
    scene.add_torque_arrow("m", origin, 0.5 * force, scale)
    direction = force / np.linalg.norm(force)
    for name, heads in (("forces/f", ["head0"]), ("torques/m", ["head0", "head1"])):
        tip_length = scale * np.linalg.norm(force) * (1.0 if name == "forces/f" else 0.5)
        last = command(scene, f"/meshcat/{name}/{heads[-1]}")["object"]["geometries"][0]
        H = transform(scene, f"/meshcat/{name}/{heads[-1]}")
        np.testing.assert_allclose(H[:3, 1], direction, atol=1e-12)  # cylinder axis y
        tip = H[:3, 3] + 0.5 * last["height"] * H[:3, 1]
        np.testing.assert_allclose(tip, origin + tip_length * direction, atol=1e-12)
        assert last["radiusTop"] == 0.0
        shaft = transform(scene, f"/meshcat/{name}/shaft")
        length = command(scene, f"/meshcat/{name}/shaft")["object"]["geometries"][0]["height"]
        tail = shaft[:3, 3] - 0.5 * length * shaft[:3, 1]
        np.testing.assert_allclose(tail, origin, atol=1e-12)
    scene.add_force_arrow("f", origin, np.zeros(3), scale)  # redrawn as nothing
    assert not find_node(scene.window.tree, ["meshcat", "forces", "f"])


def test_clear_deletes_groups_with_their_labels_and_framing():
    centre = np.array([0.5, 0.0, 0.2])
    scene = Scene()
    scene.add_object("box", "box", pin.SE3(np.eye(3), centre), [0.1] * 3)
    box_points = scene.drawn_points.copy()  # its bounding sphere's six poles
    np.testing.assert_allclose(np.linalg.norm(box_points - centre, axis=1), 0.05 * np.sqrt(3))
    scene.add_force_arrow("f", [2.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1)
    scene.add_force_arrow("f", [1.0, 1.0, 1.0], [0.0, 0.0, 1.0], 0.1)  # redrawn: replaces
    scene.add_label("f", [1.0, 1.0, 1.2], "force")
    np.testing.assert_allclose(
        scene.drawn_points, [*box_points, [1.0, 1.0, 1.0], [1.0, 1.0, 1.1], [1.0, 1.0, 1.2]]
    )
    with pytest.raises(ValueError, match="read-only"):
        scene.drawn_points[0, 0] = 0.0
    with pytest.raises(UnknownNameError, match="forces"):
        scene.clear("labels", "force")  # checked first: nothing deleted
    assert 'data-node="f"' in scene.to_html()
    scene.clear("forces", "labels")
    tree = scene.window.tree["meshcat"]
    assert "forces" not in tree and "labels" not in tree and "box" in tree["objects"]
    np.testing.assert_allclose(scene.drawn_points, box_points)
    assert "data-node=" not in scene.to_html()
    np.testing.assert_allclose(transform(scene, "/meshcat")[:3, 3], -centre)  # the box alone
    assert set(GROUPS) >= {"objects", "forces", "labels"}


def test_colours_and_opacities_are_checked():
    scene = Scene()
    with pytest.raises(InvalidValueError, match="color"):
        scene.set_legend([("too bright", (0.0, 2.0, 0.0))])
    with pytest.raises(InvalidValueError, match="opacity"):
        scene.add_object("o", "sphere", pin.SE3.Identity(), 0.1, opacity=0.0)
    with pytest.raises(InvalidValueError, match="background"):
        Scene(background=(1.0, 1.0, -0.1))
    scene.set_legend([("grey", NEUTRAL_COLOR), ("css", "red")], "<title>", ["a < b"])
    text = scene.to_html()
    assert "background:#b8babf" in text and "background:red" in text  # NEUTRAL_COLOR, CSS
    assert "<b>&lt;title&gt;</b>" in text and "a &lt; b" in text


def test_link_colors_replace_the_mesh_materials(panda):
    red = utilisation_color(1.0)
    scene = Scene()
    scene.add_robot(panda.model, panda.visual_model, panda.q0, {"panda_link7": red})
    coloured = command(scene, "/meshcat/robot/visuals/panda_link7_0")["object"]
    assert coloured["geometries"][0]["type"] == "BufferGeometry"
    assert coloured["materials"][0]["color"] == 0xE60000
    plain = command(scene, "/meshcat/robot/visuals/panda_link6_0")["object"]
    assert plain["materials"][0]["color"] == 0xB8BABF  # NEUTRAL_COLOR


def test_packed_mesh_decodes_to_the_robot_mesh(panda):
    """int16 positions times the object's matrix give coal's vertices back to 1e-5 of the size."""
    scene = Scene()
    scene.add_robot(panda.model, panda.visual_model, panda.q0)
    g = panda.visual_model.geometryObjects[panda.visual_model.getGeometryId("panda_link5_0")]
    message = command(scene, "/meshcat/robot/visuals/panda_link5_0")["object"]
    attributes = message["geometries"][0]["data"]["attributes"]
    assert attributes["position"]["type"] == "Int16Array" and attributes["position"]["normalized"]
    packed = np.frombuffer(attributes["position"]["array"].data, dtype=np.int16).reshape(-1, 3)
    H = np.array(message["object"]["matrix"]).reshape(4, 4).T  # three.js: column-major
    decoded = (packed / 32767.0) @ H[:3, :3].T + H[:3, 3]
    original = np.asarray(g.geometry.vertices())
    size = np.ptp(original, axis=0).max()
    # Every original vertex is an output vertex (split along creases, never moved).
    from scipy.spatial import cKDTree

    gap, _ = cKDTree(decoded).query(original)
    assert gap.max() < 2e-5 * size
    normals = np.frombuffer(attributes["normal"]["array"].data, dtype=np.int8).reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(normals / 127.0, axis=1), 1.0, atol=0.02)


def test_shaded_mesh_splits_a_cube_at_its_creases():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    faces = np.array(
        [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    )  # fmt: skip
    mesh = shaded_mesh(corners, faces, packed=False)
    assert mesh.positions.shape == (24, 3)  # 8 corners x 3 faces meeting at 90 degrees
    normals = np.unique(np.round(mesh.normals, 6), axis=0)
    np.testing.assert_allclose(np.abs(normals).sum(axis=1), 1.0)  # axis-aligned face normals
    assert len(normals) == 6
    smooth = shaded_mesh(corners, faces, crease_deg=100.0, packed=False)
    assert smooth.positions.shape == (8, 3)  # no crease that sharp: one normal per corner
    outward = (smooth.positions - 0.5) / np.linalg.norm(smooth.positions - 0.5, axis=1)[:, None]
    np.testing.assert_allclose(np.linalg.norm(smooth.normals, axis=1), 1.0, atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", smooth.normals, outward) > 0.9)  # between the faces


def test_move_robot_sends_transforms_and_colours_only(panda):
    """Same node names and transforms as Pinocchio's MeshcatVisualizer; no mesh sent twice."""
    q = panda.q0.copy()
    scene = Scene()
    scene.add_robot(panda.model, panda.visual_model, q)
    sent = []
    send = scene.window.send
    scene.window.send = lambda c: (sent.append(c.lower()), send(c))
    q[0] += 0.7
    scene.move_robot(q, {"panda_link3": (1.0, 0.0, 0.0)})
    assert {m["type"] for m in sent} == {"set_transform", "set_property"}
    assert [m["path"] for m in sent if m["type"] == "set_property"] == [
        "/meshcat/robot/visuals/panda_link3_0"
    ]
    reference = meshcat.Visualizer(window=InProcessWindow())
    viz = MeshcatVisualizer(panda.model, panda.collision_model, panda.visual_model)
    viz.initViewer(viewer=reference)
    viz.loadViewerModel(rootNodeName="robot")
    viz.display(q)
    ours = find_node(scene.window.tree, ["meshcat", "robot", "visuals"])
    theirs = find_node(reference.window.tree, ["meshcat", "robot", "visuals"])
    assert sorted(ours) == sorted(theirs)
    for name in theirs:
        np.testing.assert_allclose(
            transform(scene, f"/meshcat/robot/visuals/{name}"),
            np.array(umsgpack.unpackb(theirs[name].transform)["matrix"]).reshape(4, 4).T,
            atol=1e-12,
        )


def test_camera_looks_at_target_and_defaults_to_the_grasp():
    scene = Scene()
    scene.add_object("box", "box", pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.2])), [0.1] * 3)
    scene.to_html()  # frames what was drawn: centre of the box
    np.testing.assert_allclose(transform(scene, "/meshcat")[:3, 3], [-0.5, 0.0, -0.2])
    scene.add_object("ball", "sphere", pin.SE3(np.eye(3), np.array([0.5, 0.4, 0.2])), 0.05)
    scene.to_html()  # still follows what is drawn: box's bounding sphere to the ball
    y_centre = 0.5 * (-0.05 * np.sqrt(3) + 0.45)
    np.testing.assert_allclose(transform(scene, "/meshcat")[:3, 3], [-0.5, -y_centre, -0.2])
    scene.set_camera([1.0, 2.0, 3.0], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(transform(scene, "/meshcat")[:3, 3], [-0.1, -0.2, -0.3])
    camera = properties(scene, "/Cameras/default/rotated/<object>")
    np.testing.assert_allclose(camera["position"], [0.9, 2.7, -1.8])  # meshcat's y-up frame
    assert properties(scene, "/Grid") == {"visible": False}


def test_bad_input_raises_typed_errors(panda):
    scene = Scene()
    wMc = pin.SE3.Identity()
    with pytest.raises(InvalidValueError, match="mu"):
        scene.add_friction_cone("c", wMc, -0.1, HEIGHT)
    with pytest.raises(InvalidValueError, match="polyhedral_edges"):
        scene.add_friction_cone("c", wMc, MU, HEIGHT, polyhedral_edges=2)
    with pytest.raises(InvalidValueError, match="color"):
        scene.add_force_arrow("f", np.zeros(3), np.ones(3), 0.01, color=(255, 0, 0))
    with pytest.raises(NonFiniteError):
        scene.add_force_arrow("f", np.zeros(3), [np.nan, 0.0, 1.0], 0.01)
    with pytest.raises(ShapeError):
        scene.add_torque_arrow("m", np.zeros(2), np.ones(3), 0.01)
    with pytest.raises(InvalidValueError, match="shape"):
        scene.add_object("o", "torus", wMc, 0.1)
    with pytest.raises(InvalidValueError, match="name"):
        scene.add_contact_frame("", wMc, 0.02)
    with pytest.raises(ShapeError, match="q"):
        scene.add_robot(panda.model, panda.visual_model, np.zeros(3))
    with pytest.raises(UnknownNameError, match="panda_link7"):
        scene.add_robot(panda.model, panda.visual_model, panda.q0, {"panda_lnk7": (1, 0, 0)})


def test_missing_browser_says_how_to_install(tmp_path):
    with pytest.raises(BrowserNotFoundError, match="apt-get install chromium"):
        screenshot(tmp_path / "x.html", tmp_path / "x.png", browser="no-such-browser-here")


def test_screenshot_checks_its_input(tmp_path):
    with pytest.raises(InvalidValueError, match="html_path"):
        screenshot(tmp_path / "missing.html", tmp_path / "x.png")
    (tmp_path / "x.html").write_text("<html></html>")
    with pytest.raises(InvalidValueError, match="size"):
        screenshot(tmp_path / "x.html", tmp_path / "x.png", size=(0, 768))


def test_panda_scene_is_one_self_contained_file(panda, tmp_path):
    scene = grasp_scene(panda)
    path = scene.save_html(tmp_path / "grasp.html")
    text = path.read_text()
    assert 1e6 < path.stat().st_size < 5e6  # the Panda's meshes are inlined, packed
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", text))
    assert urls and all(url.startswith("http://www.w3.org/") for url in urls), urls
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text)
    assert 'id="legend"' in text and "u = 0.5" in text


@pytest.mark.browser
def test_panda_scene_renders_offline_with_cones_and_arrows(panda, tmp_path):
    full = grasp_scene(panda).save_html(tmp_path / "full.html")
    bare = grasp_scene(panda, cones=False, arrows=False).save_html(tmp_path / "bare.html")
    elapsed = screenshot(full, tmp_path / "full.png", size=(1024, 768))
    screenshot(bare, tmp_path / "bare.png", size=(1024, 768))
    assert elapsed < RENDER_LIMIT_S
    assert Image.open(tmp_path / "full.png").size == (1024, 768)
    seen, control = hue_counts(tmp_path / "full.png"), hue_counts(tmp_path / "bare.png")
    assert 0.2 < seen["background"] / (1024 * 768) < 0.8  # white background, not blank
    assert seen["red link"] > 2000  # link_colors reached the meshes (joint 7 at 100 %)
    # Arrow and cone hues come from the arrows and cones, not from the robot or the ball.
    assert seen["arrow"] > 200 and control["arrow"] < 0.05 * seen["arrow"], (seen, control)
    assert seen["cone"] > 1000 and control["cone"] < 0.05 * seen["cone"], (seen, control)
