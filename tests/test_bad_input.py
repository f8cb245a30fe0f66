"""Bad input: every case gives a typed StaticsError (exit status 2 on the command line, one
line, no traceback) or the correct answer; never another exception or a silent wrong result.

The concrete cases are tables: ``TYPED`` (each must raise a StaticsError), ``CORRECT``
(each must return the right answer) and ``CLI_BAD`` (each must exit 2 with one line).
Hypothesis then draws random invalid arguments for the main entry points.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

import robots
import statics
from statics import (
    Contact,
    ContactForceSolver,
    Grasp,
    RigidObject,
    StaticsError,
    contact_forces,
    detect_contacts,
    evaluate_grasps,
    ferrari_canny,
    force_closure,
    gravity_wrench,
    polyhedral_cone,
    task_wrench_scale,
    torque_budget,
    wrench_closure,
)
from statics.analysis.quality import random_sphere_grasps
from statics.cli.main import main
from statics.model.grasp import box_grasp
from statics.pictures.viz import Scene

ROOT = Path(__file__).resolve().parents[1]
EYE = np.eye(3)
W_ANTIPODAL = np.hstack([np.eye(6), -np.eye(6)])


@pytest.fixture(scope="module")
def hand() -> robots.Assembly:
    return robots.load("allegro")


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """Bad files of every kind: missing, text, symlinked, junk and truncated zips..."""
    root = tmp_path_factory.mktemp("bad")
    text = root / "notes.txt"
    text.write_text("not a mesh\n")
    (root / "link.stl").symlink_to(text)
    facets = "".join(
        f"facet normal 0 0 1\nouter loop\nvertex {a}\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\n"
        for a in ("0 0 0", "0 0 1", "1 1 1")
    )
    (root / "nan.stl").write_text("solid t\n" + facets.replace("1 1 1", "nan 0 0") + "endsolid t\n")
    (root / "huge.stl").write_text(
        "solid t\n" + facets.replace("1 1 1", "1e300 0 0") + "endsolid t\n"
    )
    (root / "far.stl").write_text(
        "solid t\n" + facets.replace("1 1 1", "1e10 0 0") + "endsolid t\n"
    )
    (root / "junk.npz").write_bytes(b"PK\x03\x04 this is not a zip")
    good = root / "good.npz"
    points, normals = random_sphere_grasps(3, 4, seed=0)
    np.savez(good, points=points, normals=normals)
    (root / "truncated.npz").write_bytes(good.read_bytes()[:200])
    np.save(root / "array.npy", points)
    (root / "array.npy").rename(root / "renamed.npz")
    np.savez(root / "strings.npz", points=np.full((2, 4, 3), "a"), normals=np.full((2, 4, 3), "b"))
    np.savez(root / "empty_k.npz", points=np.zeros((2, 0, 3)), normals=np.zeros((2, 0, 3)))
    np.savez(root / "no_normals.npz", points=points)
    zero = normals.copy()
    zero[1, 2] = 0.0
    np.savez(root / "zero_normal.npz", points=points, normals=zero)
    (root / "folder").mkdir()
    return {path.name: path for path in root.iterdir()} | {"root": root}


def _q(hand: robots.Assembly) -> np.ndarray:
    return np.array(hand.q_grasp)


#: name -> call that must raise a StaticsError.
TYPED: dict[str, Callable[[robots.Assembly, dict[str, Path]], object]] = {
    "Contact mu='abc'": lambda h, f: Contact(pin.SE3.Identity(), "point", "abc"),
    "Contact mu=None": lambda h, f: Contact(pin.SE3.Identity(), "point", None),
    "Contact mu=[0.5]": lambda h, f: Contact(pin.SE3.Identity(), "point", [0.5]),
    "Contact mu=1j": lambda h, f: Contact(pin.SE3.Identity(), "point", 1j),
    "Contact mu=True": lambda h, f: Contact(pin.SE3.Identity(), "point", True),
    "Contact mu=nan": lambda h, f: Contact(pin.SE3.Identity(), "point", float("nan")),
    "Contact mu=-1": lambda h, f: Contact(pin.SE3.Identity(), "point", -1.0),
    "Contact gamma='x'": lambda h, f: Contact(pin.SE3.Identity(), "soft", 0.5, "x"),
    "Contact name=3": lambda h, f: Contact(pin.SE3.Identity(), "point", 0.5, 0.0, 3),
    "Contact oMc 2I": lambda h, f: Contact(2.0 * np.eye(4), "point"),
    "Contact point strings": lambda h, f: Contact.from_point_normal(["a", "b", "c"], [0, 0, 1]),
    "Contact point ragged": lambda h, f: Contact.from_point_normal([[0, 1], [2]], [0, 0, 1]),
    "Contact normal zero": lambda h, f: Contact.from_point_normal([0, 0, 0], [0, 0, 0]),
    "from_points_normals lengths": lambda h, f: Grasp.from_points_normals(
        np.zeros((3, 3)), np.ones((2, 3))
    ),
    "from_points_normals ragged": lambda h, f: Grasp.from_points_normals(
        [[0, 0, 1], [0, 1]], [[0, 0, 1], [0, 0, 1]]
    ),
    "from_points_normals strings": lambda h, f: Grasp.from_points_normals("abc", [0, 0, 1]),
    "Grasp(None)": lambda h, f: Grasp(None),
    "Grasp([None])": lambda h, f: Grasp([None]),
    "Grasp([])": lambda h, f: Grasp([]),
    "Grasp.split zeros(3) of 8": lambda h, f: box_grasp().split(np.zeros(3)),
    "Grasp.split strings": lambda h, f: box_grasp().split(["a"] * 8),
    "cone gamma 5e-324": lambda h, f: polyhedral_cone("soft", 0.5, 5e-324),
    "cone mu 1e300": lambda h, f: polyhedral_cone("point", 1e300),
    "cone edges uint64 2**63": lambda h, f: polyhedral_cone("point", 0.5, 0.0, np.uint64(2**63)),
    "cone edges 10000": lambda h, f: polyhedral_cone("point", 0.5, 0.0, 10000),
    "cone edges 2": lambda h, f: polyhedral_cone("point", 0.5, 0.0, 2),
    "cone edges 8.0": lambda h, f: polyhedral_cone("point", 0.5, 0.0, 8.0),
    "cone edges True": lambda h, f: polyhedral_cone("point", 0.5, 0.0, True),
    "cone model 'x'": lambda h, f: polyhedral_cone("x", 0.5),
    "cone_margin nan": lambda h, f: statics.cone_margin([np.nan, 0, 1], "point", 0.5),
    "cone_margin mu str": lambda h, f: statics.cone_margin([0, 0, 1], "point", "0.5"),
    "in_cone tol nan": lambda h, f: statics.in_cone([0, 0, 1], "point", 0.5, 0.0, np.nan),
    "wrench_closure strings": lambda h, f: wrench_closure(np.full((6, 3), "x")),
    "wrench_closure (5, g)": lambda h, f: wrench_closure(np.ones((5, 4))),
    "wrench_closure nan": lambda h, f: wrench_closure(np.full((6, 3), np.nan)),
    "force_closure(None)": lambda h, f: force_closure(None),
    "force_closure edges 1e4": lambda h, f: force_closure(box_grasp(), 10000),
    "ferrari_canny length 0": lambda h, f: ferrari_canny(box_grasp(), length=0.0),
    "ferrari_canny length 'a'": lambda h, f: ferrari_canny(box_grasp(), length="a"),
    "ferrari_canny norm 'L3'": lambda h, f: ferrari_canny(box_grasp(), "L3"),
    "task_wrench_scale f_max [1,2,3]": lambda h, f: task_wrench_scale(
        box_grasp(), np.ones(6), f_max=[1, 2, 3]
    ),
    "task_wrench_scale zero wrench": lambda h, f: task_wrench_scale(box_grasp(), np.zeros(6)),
    "task_wrench_scale strings": lambda h, f: task_wrench_scale(box_grasp(), ["a"] * 6),
    "gravity_wrench g (0, 0)": lambda h, f: gravity_wrench(1, EYE, (0, 0)),
    "gravity_wrench 2I": lambda h, f: gravity_wrench(1, 2 * EYE),
    "gravity_wrench g nan": lambda h, f: gravity_wrench(1, EYE, (0, 0, np.nan)),
    "gravity_wrench mass 'a'": lambda h, f: gravity_wrench("a", EYE),
    "gravity_wrench mass 1e300": lambda h, f: gravity_wrench(1e300, EYE),
    "contact_forces eps=0": lambda h, f: contact_forces(box_grasp(), np.ones(6), eps=0.0),
    "contact_forces eps=nan": lambda h, f: contact_forces(box_grasp(), np.ones(6), eps=np.nan),
    "contact_forces max_iter=0": lambda h, f: contact_forces(box_grasp(), np.ones(6), max_iter=0),
    "contact_forces max_iter 1.5": lambda h, f: contact_forces(
        box_grasp(), np.ones(6), max_iter=1.5
    ),
    "contact_forces weights 1e300 ratio": lambda h, f: contact_forces(
        box_grasp(), np.ones(6), weights=np.r_[1e300, np.ones(7)]
    ),
    "contact_forces w_ext strings": lambda h, f: contact_forces(box_grasp(), ["a"] * 6),
    "contact_forces w_ext (5,)": lambda h, f: contact_forces(box_grasp(), np.ones(5)),
    "contact_forces w_ext 1e300": lambda h, f: contact_forces(box_grasp(), np.full(6, 1e300)),
    "contact_forces grasp None": lambda h, f: contact_forces(None, np.ones(6)),
    "ContactForceSolver(None)": lambda h, f: ContactForceSolver(None),
    "normal_bounds strings": lambda h, f: ContactForceSolver(box_grasp(), normal_bounds=["a", "b"]),
    "max_normal_force 'a'": lambda h, f: ContactForceSolver(box_grasp(), max_normal_force="a"),
    "evaluate_grasps k = 0": lambda h, f: evaluate_grasps(np.zeros((3, 0, 3)), np.zeros((3, 0, 3))),
    "evaluate_grasps N = 0": lambda h, f: evaluate_grasps(np.zeros((0, 4, 3)), np.zeros((0, 4, 3))),
    "evaluate_grasps strings": lambda h, f: evaluate_grasps(
        np.full((1, 4, 3), "a"), np.ones((1, 4, 3))
    ),
    "evaluate_grasps shapes": lambda h, f: evaluate_grasps(np.ones((2, 4, 3)), np.ones((2, 3, 3))),
    "evaluate_grasps edges 1e4": lambda h, f: evaluate_grasps(
        *random_sphere_grasps(1, 4, 0), edges=10000
    ),
    "evaluate_grasps mu 'a'": lambda h, f: evaluate_grasps(*random_sphere_grasps(1, 4, 0), mu="a"),
    "random_sphere_grasps seed -1": lambda h, f: random_sphere_grasps(1, 4, -1),
    "random_sphere_grasps n 'a'": lambda h, f: random_sphere_grasps("a", 4, 0),
    "random_sphere_grasps n 0": lambda h, f: random_sphere_grasps(0, 4, 0),
    "batch of 1e8 grasps": lambda h, f: statics.analysis.quality.check_batch_size(10**8, 4, 8),
    "torque_budget(None, q)": lambda h, f: torque_budget(None, _q(h)),
    "torque_budget q + 100": lambda h, f: torque_budget(h, _q(h) + 100),
    "torque_budget q strings": lambda h, f: torque_budget(h, ["a"] * h.model.nq),
    "torque_budget q short": lambda h, f: torque_budget(h, _q(h)[:-1]),
    "torque_budget q nan": lambda h, f: torque_budget(h, _q(h) * np.nan),
    "torque_budget mass 1e300": lambda h, f: torque_budget(h, _q(h), object_mass=1e300),
    "torque_budget mass 'a'": lambda h, f: torque_budget(h, _q(h), object_mass="a"),
    "torque_budget mu 'a'": lambda h, f: torque_budget(h, _q(h), mu="a"),
    "torque_budget held 'x'": lambda h, f: torque_budget(h, _q(h), "x"),
    "torque_budget edges 1e4": lambda h, f: torque_budget(h, _q(h), edges=10000),
    "torque_budget task 1e300": lambda h, f: torque_budget(h, _q(h), task_wrench=np.full(6, 1e300)),
    "close_hand(asm, None)": lambda h, f: robots.close_hand(h, None),
    "close_hand(None, obj)": lambda h, f: robots.close_hand(None, RigidObject.sphere(0.03)),
    "close_hand fingertips 'x'": lambda h, f: robots.close_hand(
        h, RigidObject.sphere(0.03), fingertips="index"
    ),
    "detect_contacts(None, ...)": lambda h, f: detect_contacts(
        None, _q(h), RigidObject.sphere(0.03)
    ),
    "detect_contacts(asm, q, None)": lambda h, f: detect_contacts(h, _q(h), None),
    "robots.load(['panda'])": lambda h, f: robots.load(["panda"]),
    "robots.load(None)": lambda h, f: robots.load(None),
    "place_object(None, q)": lambda h, f: robots.place_object(None, _q(h)),
    "sphere fitted to the open hand": lambda h, f: h.place_object(h.q_open),
    "RigidObject.sphere(-1)": lambda h, f: RigidObject.sphere(-1.0),
    "RigidObject.sphere('a')": lambda h, f: RigidObject.sphere("a"),
    "RigidObject.sphere(1e300)": lambda h, f: RigidObject.sphere(1e300),
    "RigidObject.convex 1e300": lambda h, f: RigidObject.convex(np.r_[np.eye(3), [[1e300, 0, 0]]]),
    "RigidObject.convex nan": lambda h, f: RigidObject.convex(np.r_[np.eye(3), [[np.nan, 0, 0]]]),
    "from_mesh missing": lambda h, f: RigidObject.from_mesh(f["root"] / "missing.stl"),
    "from_mesh symlink to text": lambda h, f: RigidObject.from_mesh(f["link.stl"]),
    "from_mesh /dev/null": lambda h, f: RigidObject.from_mesh("/dev/null"),
    "from_mesh folder": lambda h, f: RigidObject.from_mesh(f["folder"]),
    "from_mesh nan vertex": lambda h, f: RigidObject.from_mesh(f["nan.stl"]),
    "from_mesh 1e300 vertex": lambda h, f: RigidObject.from_mesh(f["huge.stl"]),
    "from_mesh 1e10 vertex": lambda h, f: RigidObject.from_mesh(f["far.stl"]),
    "RigidObject.parse sphere:abc": lambda h, f: RigidObject.parse("sphere:abc"),
    "add_object missing mesh": lambda h, f: Scene().add_object(
        "o", "mesh", np.eye(4), mesh_path=f["root"] / "missing.stl"
    ),
    "add_object symlink to text": lambda h, f: Scene().add_object(
        "o", "mesh", np.eye(4), mesh_path=f["link.stl"]
    ),
    "save_html missing folder": lambda h, f: Scene().save_html(f["root"] / "no" / "x.html"),
    "save_html directory": lambda h, f: Scene().save_html(f["folder"]),
    "save_html /dev/full": lambda h, f: Scene().save_html("/dev/full"),
    "screenshot missing html": lambda h, f: statics.pictures.viz.screenshot(
        f["root"] / "missing.html", f["root"] / "x.png"
    ),
    "box_grasp r = -1": lambda h, f: box_grasp(-1.0),
    "joint_torques data None": lambda h, f: statics.joint_torques(
        h.model, None, _q(h), [], [], np.zeros((0, 6))
    ),
}


def _error_of(call: Callable[[], object]) -> BaseException | None:
    try:
        call()
    except Exception as error:  # the test classifies every outcome
        return error
    return None


@pytest.mark.parametrize("case", sorted(TYPED))
def test_bad_input_gives_a_typed_one_line_error(case, hand, files):
    error = _error_of(lambda: TYPED[case](hand, files))
    assert error is not None, f"{case}: accepted silently"
    assert isinstance(error, StaticsError), f"{case}: {type(error).__name__}: {error}"
    message = str(error)
    assert "\n" not in message and len(message) < 600, message


def test_the_table_catches_a_wrong_classification():
    """The classifier above fails on a call that returns or leaks another error."""
    assert _error_of(lambda: 1) is None
    assert not isinstance(_error_of(lambda: int("x")), StaticsError)


def test_error_messages_name_argument_value_and_index():
    error = _error_of(lambda: evaluate_grasps(np.ones((4, 4, 3)), np.full((4, 4, 3), np.nan)))
    assert "normals" in str(error) and "index (0, 0, 0)" in str(error)
    error = _error_of(lambda: torque_budget(robots.load("allegro"), np.full(16, 5.0)))
    assert "q[0]" in str(error) and "allow_outside_limits" in str(error)
    error = _error_of(lambda: wrench_closure(np.zeros((6, 1000)) + np.nan))
    assert "array" not in str(error) or "..." in str(error)
    error = _error_of(lambda: RigidObject.convex(np.r_[np.eye(3), [[1e300, 0, 0]]]))
    assert "too large" in str(error) and "NaN or infinite" not in str(error)
    error = _error_of(lambda: robots.load("allegro").place_object(robots.load("allegro").q_open))
    assert "diameter" in str(error) and "fingertip distance" in str(error)


# --- correct answers at the edges ---------------------------------------------------


def _two_soft(r: float, mu: float, gamma: float) -> Grasp:
    return box_grasp(r, mu, gamma)


def _far(grasp: Grasp, distance: float = 1000.0) -> Grasp:
    oMn = pin.SE3(pin.rpy.rpyToMatrix(0.3, -1.0, 2.0), np.array([distance, -0.3 * distance, 20]))
    return grasp.expressed_in(oMn)


CORRECT: dict[str, Callable[[robots.Assembly], bool]] = {
    "wrench_closure(1e-12 [I, -I]) closes": lambda h: bool(wrench_closure(1e-12 * W_ANTIPODAL)),
    "wrench_closure(1e12 [I, -I]) closes": lambda h: bool(wrench_closure(1e12 * W_ANTIPODAL)),
    "wrench_closure torques in mm": lambda h: (
        wrench_closure(np.diag([1, 1, 1, 1e3, 1e3, 1e3]) @ W_ANTIPODAL).margin
        == pytest.approx(wrench_closure(W_ANTIPODAL).margin)
    ),
    "closure = epsilon > 0, mu = 1e8": lambda h: (
        bool(force_closure(_two_soft(0.05, 1e8, 1e-3)))
        == (ferrari_canny(_two_soft(0.05, 1e8, 1e-3)).value > 0)
        is True
    ),
    "closure = epsilon > 0, gamma = 1e-10": lambda h: (
        bool(force_closure(_two_soft(0.05, 0.5, 1e-10)))
        == (ferrari_canny(_two_soft(0.05, 0.5, 1e-10)).value > 0)
        is True
    ),
    "closure 1000 m away (1 mm grasp)": lambda h: (
        bool(force_closure(_far(_two_soft(1e-3, 0.5, 1e-6)))) is True
    ),
    "closure 1000 m away (5 cm grasp)": lambda h: (
        bool(force_closure(_far(_two_soft(0.05, 0.5, 2e-3)))) is True
    ),
    "closure in mm = closure in m": lambda h: (
        force_closure(_two_soft(50.0, 0.5, 2.0)).margin
        == pytest.approx(force_closure(_two_soft(0.05, 0.5, 2e-3)).margin, rel=1e-6)
    ),
    "weights 1e300 = no weights": lambda h: np.allclose(
        contact_forces(
            _two_soft(0.05, 0.5, 2e-3), gravity_wrench(0.3, EYE), weights=np.full(8, 1e300)
        ).forces,
        contact_forces(_two_soft(0.05, 0.5, 2e-3), gravity_wrench(0.3, EYE)).forces,
        atol=1e-6,
    ),
    "edges np.uint64(8)": lambda h: polyhedral_cone("point", 0.5, 0.0, np.uint64(8)).edges == 8,
    "gamma 1e-12 accepted": lambda h: np.isfinite(polyhedral_cone("soft", 0.5, 1e-12).faces).all(),
    "split of 8 components": lambda h: [len(x) for x in box_grasp().split(np.arange(8))] == [4, 4],
    "q outside limits when allowed": lambda h: (
        torque_budget(
            h,
            np.array(h.model.upperPositionLimit) + 0.01,
            h.place_object(h.q_grasp),
            allow_outside_limits=True,
        ).tau.shape
        == (h.model.nv,)
    ),
    "q on the limits": lambda h: (
        torque_budget(h, np.array(h.model.upperPositionLimit), h.place_object(h.q_grasp)).tau.shape
        == (h.model.nv,)
    ),
    "place_object at the grasp still fits": lambda h: h.place_object(h.q_grasp).shape.radius > 0,
}


@pytest.mark.parametrize("case", sorted(CORRECT))
def test_edge_input_gives_the_correct_answer(case, hand):
    assert CORRECT[case](hand), case


def test_write_atomic_leaves_no_temporary_file_and_keeps_the_old_one(tmp_path):
    from statics.validation import write_atomic

    target = tmp_path / "out.json"
    target.write_text("old")
    write_atomic("out", target, "new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    with pytest.raises(StaticsError):
        write_atomic("out", tmp_path / "missing" / "x.json", "data")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


# --- the command line -----------------------------------------------------------------


def _cli_cases(f: dict[str, Path]) -> dict[str, list[str]]:
    root = f["root"]
    return {
        "budget --json missing folder": ["budget", "--json", str(root / "no" / "x.json")],
        "budget --json directory": ["budget", "--json", str(f["folder"])],
        "budget --json /dev/full": ["budget", "--json", "/dev/full"],
        "budget --html missing folder": ["budget", "--html", str(root / "no" / "x.html")],
        "budget --mass 1e300": ["budget", "--mass", "1e300"],
        "budget --mass nan": ["budget", "--mass", "nan"],
        "budget --mu -1": ["budget", "--robot", "allegro", "--mu", "-1"],
        "budget --edges 10000": ["budget", "--robot", "allegro", "--edges", "10000"],
        "budget --robot nope": ["budget", "--robot", "nope"],
        "budget --object mesh:missing": [
            "budget",
            "--robot",
            "allegro",
            "--object",
            f"mesh:{root / 'missing.stl'}",
        ],
        "budget --object sphere:abc": ["budget", "--robot", "allegro", "--object", "sphere:abc"],
        "show --html missing folder": ["show", "--html", str(root / "no" / "x.html")],
        "show --side -1": ["show", "--side", "-1", "--html", str(root / "s.html")],
        "show --mass nan": ["show", "--mass", "nan", "--html", str(root / "s.html")],
        "evaluate --seed -1": ["evaluate", "--seed", "-1", "--random", "3"],
        "evaluate --random 0": ["evaluate", "--random", "0"],
        "evaluate --random 10000000": ["evaluate", "--random", "10000000"],
        "evaluate --contacts 0": ["evaluate", "--contacts", "0", "--random", "3"],
        "evaluate --edges 10000": ["evaluate", "--edges", "10000", "--random", "3"],
        "evaluate --json /dev/full": ["evaluate", "--random", "3", "--json", "/dev/full"],
        "evaluate --grasps missing": ["evaluate", "--grasps", str(root / "missing.npz")],
        "evaluate --grasps folder": ["evaluate", "--grasps", str(f["folder"])],
        "evaluate --grasps junk zip": ["evaluate", "--grasps", str(f["junk.npz"])],
        "evaluate --grasps truncated zip": ["evaluate", "--grasps", str(f["truncated.npz"])],
        "evaluate --grasps /dev/null": ["evaluate", "--grasps", "/dev/null"],
        "evaluate --grasps renamed .npy": ["evaluate", "--grasps", str(f["renamed.npz"])],
        "evaluate --grasps strings": ["evaluate", "--grasps", str(f["strings.npz"])],
        "evaluate --grasps (N, 0, 3)": ["evaluate", "--grasps", str(f["empty_k.npz"])],
        "evaluate --grasps no normals": ["evaluate", "--grasps", str(f["no_normals.npz"])],
        "evaluate --grasps zero normal": ["evaluate", "--grasps", str(f["zero_normal.npz"])],
        "evaluate --grasps text": ["evaluate", "--grasps", str(f["notes.txt"])],
    }


CLI_CASE_NAMES = sorted(
    _cli_cases(
        {"root": Path("x")}
        | dict.fromkeys(
            [
                "folder",
                "junk.npz",
                "truncated.npz",
                "renamed.npz",
                "strings.npz",
                "empty_k.npz",
                "no_normals.npz",
                "zero_normal.npz",
                "notes.txt",
            ],
            Path("x"),
        )
    )
)


@pytest.mark.parametrize("case", CLI_CASE_NAMES)
def test_cli_bad_input_exits_2_with_one_line(case, files, capsys):
    argv = _cli_cases(files)[case]
    status = main([*argv, "--no-progress"] if argv[0] == "evaluate" else argv)
    err = capsys.readouterr().err.strip()
    assert status == 2, (case, status, err)
    assert len(err.splitlines()) == 1 and err.startswith("statics "), err
    assert not (files["root"] / "no").exists()


def test_cli_writes_no_file_when_the_work_fails(files, capsys):
    """An output path that is fine but a run that fails: nothing is written."""
    target = files["root"] / "never.json"
    status = main(["evaluate", "--grasps", str(files["junk.npz"]), "--json", str(target)])
    assert status == 2 and not target.exists()
    capsys.readouterr()


def _run(*argv: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "statics", *argv],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )


def test_cli_in_a_subprocess_shows_no_traceback(files):
    for argv in (
        ["evaluate", "--seed", "-1"],
        ["evaluate", "--grasps", str(files["junk.npz"])],
        ["budget", "--mass", "1e300"],
    ):
        done = _run(*argv)
        assert done.returncode == 2, done.stderr
        assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_cli_into_a_closed_pipe_is_quiet():
    """``statics evaluate | head -1``: the reader leaves, the command exits 0 quietly."""
    script = (
        f"{sys.executable} -m statics evaluate --random 20 --no-progress "
        "| (exec 0<&-; true); echo ${PIPESTATUS[0]}"
    )
    done = subprocess.run(
        ["bash", "-c", script],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    assert done.stdout.strip() == "0", done.stderr
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr, done.stderr


# --- random invalid arguments -----------------------------------------------------------

#: Values that are not real numbers, or not finite ones.
NOT_A_NUMBER = st.one_of(
    st.none(),
    st.text(max_size=3),
    st.complex_numbers(allow_nan=False, min_magnitude=1e-3),
    st.lists(st.floats(allow_nan=False), min_size=0, max_size=2),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), -1.0, 1e300, True]),
)


@given(mu=NOT_A_NUMBER)
def test_random_bad_friction_is_a_typed_error(mu):
    with pytest.raises(StaticsError):
        Contact(pin.SE3.Identity(), "point", mu)
    with pytest.raises(StaticsError):
        polyhedral_cone("soft", 0.5, mu)


@given(
    edges=st.one_of(
        NOT_A_NUMBER,
        st.integers(max_value=2),
        st.integers(min_value=65, max_value=2**70),
        st.floats(min_value=3, max_value=64),
    )
)
def test_random_bad_edges_are_a_typed_error(edges):
    if isinstance(edges, int) and not isinstance(edges, bool) and 3 <= edges <= 64:
        return
    with pytest.raises(StaticsError):
        polyhedral_cone("point", 0.5, 0.0, edges)


@given(
    shape=st.lists(st.integers(0, 4), min_size=0, max_size=4).map(tuple),
    fill=st.sampled_from([0.0, np.nan, np.inf, 1.0]),
)
def test_random_wrench_arrays_never_leak_another_error(shape, fill):
    W = np.full(shape, fill)
    error = _error_of(lambda: wrench_closure(W))
    assert error is None or isinstance(error, StaticsError), repr(error)
    error = _error_of(lambda: evaluate_grasps(W, W))
    assert error is None or isinstance(error, StaticsError), repr(error)


@given(
    argv=st.lists(
        st.sampled_from(
            [
                "--mu",
                "--gamma",
                "--edges",
                "--seed",
                "--random",
                "--contacts",
                "-1",
                "0",
                "nan",
                "1e300",
                "abc",
                "3",
                "inf",
                "--model",
                "soft",
                "point",
                "--no-progress",
            ]
        ),
        max_size=6,
    )
)
def test_random_evaluate_options_exit_0_or_2(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(["evaluate", "--random", "2", "--no-progress", *argv])
        except SystemExit as exit_:  # argparse's own refusal of an option
            status = exit_.code
    assert status in (0, 2), err.getvalue()
    assert "Traceback" not in err.getvalue()


# --- sweeps, trajectory files, Dask arguments and outputs -------------------------------

import collections  # noqa: E402  (this section's own imports)

from statics import distributed as dist  # noqa: E402
from statics.limits import MAX_INPUT_FILE_BYTES  # noqa: E402
from statics.manipulator.trajectory import (  # noqa: E402
    read_result_csv,
    read_trajectory,
    write_result_csv,
)
from statics.pictures.plots import trajectory_plot, workspace_plot  # noqa: E402


@pytest.fixture(scope="module")
def traj(tmp_path_factory, hand) -> dict[str, Path]:
    """Trajectory files of every bad kind for the allegro hand (nq = 16), and good ones."""
    import os

    root = tmp_path_factory.mktemp("traj")
    nq = hand.model.nq
    q = np.array(hand.q_grasp)
    os.mkfifo(root / "fifo.csv")
    (root / "folder.csv").mkdir()
    (root / "good.csv").write_text("joint_0.0,t\n0.1,0\n")
    np.save(root / "good.npy", np.tile(q, (3, 1)))
    texts = {
        "empty.csv": "",
        "spaces.csv": "   \n",
        "header_only.csv": "joint_0.0\n",
        "blank_row.csv": "joint_0.0\n0.1\n\n",
        "nan.csv": "joint_0.0\nnan\n",
        "inf.csv": "joint_0.0\n-inf\n",
        "overflow.csv": "joint_0.0\n1e400\n",
        "word.csv": "joint_0.0\nabc\n",
        "empty_cell.csv": "joint_0.0,t\n,0\n",
        "complex.csv": "joint_0.0\n1+2j\n",
        "ragged.csv": "joint_0.0,t\n0.1\n",
        "unknown.csv": "joint_0.O\n0.1\n",
        "twice.csv": "joint_0.0,joint_0.0\n0.1,0.2\n",
        "outside.csv": "joint_0.0\n100.0\n",
        "long_name.csv": "j" * 5000 + "\n0.1\n",
        "huge_field.csv": "joint_0.0\n" + "1" * 200_000 + "\n",
    }
    for name, text in texts.items():
        (root / name).write_text(text)
    (root / "nul.csv").write_bytes(b"joint_0.0\n0.1\x00\n")
    (root / "latin1.csv").write_bytes("joint_0.0\n0,1\xe9\n".encode("latin-1"))
    (root / "binary.csv").write_bytes(bytes(range(256)) * 4)
    (root / "utf16.csv").write_text("joint_0.0\n0.1\n", encoding="utf-16")
    arrays = {
        "complex.npy": np.tile(q, (2, 1)) + 1j,
        "strings.npy": np.full((2, nq), "a"),
        "bools.npy": np.zeros((2, nq), dtype=bool),
        "wide.npy": np.zeros((2, nq + 1)),
        "cube.npy": np.zeros((2, 2, nq)),
        "empty.npy": np.zeros((0, nq)),
        "scalar.npy": np.float64(1.0),
        "nan.npy": np.full((2, nq), np.nan),
        "structured.npy": np.zeros(2, dtype=[("a", "f8"), ("b", "f8")]),
    }
    for name, array in arrays.items():
        np.save(root / name, array)
    np.save(root / "objects.npy", np.array([[None] * nq], dtype=object), allow_pickle=True)
    (root / "truncated.npy").write_bytes((root / "good.npy").read_bytes()[:150])
    (root / "text.npy").write_text("not an array\n")
    with (root / "lying.npy").open("wb") as stream:  # the header claims 10^9 rows
        header = {"descr": "<f8", "fortran_order": False, "shape": (10**9, nq)}
        np.lib.format.write_array_header_1_0(stream, header)
        stream.write(b"\0" * 64)
    with (root / "sparse.csv").open("wb") as stream:  # over the limit, no disk used
        stream.truncate(MAX_INPUT_FILE_BYTES + 1)
    return {path.name: path for path in root.iterdir()} | {"root": root}


_TINY: dict[str, statics.Sweep] = {}


def _tiny(h: robots.Assembly) -> statics.Sweep:
    """A sweep of two configurations of the hand (made once)."""
    if "sweep" not in _TINY:
        _TINY["sweep"] = statics.sweep(h, np.tile(h.q_grasp, (2, 1)))
    return _TINY["sweep"]


def _Q(h: robots.Assembly, n: int = 2) -> np.ndarray:
    return np.tile(np.array(h.q_grasp), (n, 1))


def _sweep(h: robots.Assembly, Q: object = None, held: object = None, **kwargs: object) -> object:
    return statics.sweep(h, _Q(h) if Q is None else Q, held, **kwargs)


def _held(h: robots.Assembly) -> statics.HeldObject:
    return h.place_object(h.q_grasp)


def _with(h: robots.Assembly, i: int, j: int, value: float) -> np.ndarray:
    Q = _Q(h, 3)
    Q[i, j] = value
    return Q


def _lock_recipe() -> object:
    import functools
    import threading

    return functools.partial(robots.load, threading.Lock())


def _read(f: dict[str, Path], name: str, h: robots.Assembly) -> object:
    return read_trajectory(f[name], h.model, h.q_grasp)


def _gen_list(iterator: object) -> object:
    return list(iterator)  # type: ignore[call-overload]


P = "functools.partial"

#: name -> call (hand, trajectory files) that must raise a StaticsError.
SWEEP_TYPED: dict[str, Callable[[robots.Assembly, dict[str, Path]], object]] = {
    "sweep robot None": lambda h, f: statics.sweep(None, _Q(h)),
    "sweep robot 'ur5_allegro'": lambda h, f: statics.sweep("ur5_allegro", _Q(h)),
    "sweep robot = model": lambda h, f: statics.sweep(h.model, _Q(h)),
    "sweep Q 'abc'": lambda h, f: _sweep(h, "abc"),
    "sweep Q b'abc'": lambda h, f: _sweep(h, b"abc"),
    "sweep Q None": lambda h, f: statics.sweep(h, None),
    "sweep Q 3.0": lambda h, f: _sweep(h, 3.0),
    "sweep Q {}": lambda h, f: _sweep(h, {}),
    "sweep Q ragged": lambda h, f: _sweep(h, [list(h.q_grasp), list(h.q_grasp)[:3]]),
    "sweep Q list of strings": lambda h, f: _sweep(h, [[str(v) for v in h.q_grasp]]),
    "sweep Q string array": lambda h, f: _sweep(h, _Q(h).astype(str)),
    "sweep Q complex": lambda h, f: _sweep(h, _Q(h) + 0j),
    "sweep Q complex list": lambda h, f: _sweep(h, [[complex(v) for v in h.q_grasp]]),
    "sweep Q booleans": lambda h, f: _sweep(h, np.ones((2, 16), dtype=bool)),
    "sweep Q objects": lambda h, f: _sweep(h, _Q(h).astype(object)),
    "sweep Q with None": lambda h, f: _sweep(h, [[None] * 16]),
    "sweep Q 1-D": lambda h, f: _sweep(h, np.array(h.q_grasp)),
    "sweep Q 3-D": lambda h, f: _sweep(h, _Q(h)[None]),
    "sweep Q one column short": lambda h, f: _sweep(h, _Q(h)[:, :-1]),
    "sweep Q empty": lambda h, f: _sweep(h, np.zeros((0, 16))),
    "sweep Q empty list": lambda h, f: _sweep(h, []),
    "sweep Q nan last row": lambda h, f: _sweep(h, _with(h, 2, 3, np.nan)),
    "sweep Q inf first row": lambda h, f: _sweep(h, _with(h, 0, 0, np.inf)),
    "sweep Q -inf in chunk 2": lambda h, f: _sweep(h, _with(h, 2, 5, -np.inf), chunk_size=1),
    "sweep Q 1e300": lambda h, f: _sweep(h, _with(h, 1, 0, 1e300)),
    "sweep Q outside limits (row 2)": lambda h, f: _sweep(h, _with(h, 2, 0, 100.0)),
    "sweep Q -100 in chunk 3": lambda h, f: _sweep(h, _with(h, 2, 1, -100.0), chunk_size=1),
    "sweep 10^9 configurations": lambda h, f: _sweep(h, np.broadcast_to(h.q_grasp, (10**9, 16))),
    "sweep 10^6 in one chunk of 10^9": lambda h, f: _sweep(
        h, np.broadcast_to(h.q_grasp, (10**6, 16)), chunk_size=10**9
    ),
    "sweep replace_each 'no'": lambda h, f: _sweep(h, replace_each="no"),
    "sweep replace_each None": lambda h, f: _sweep(h, replace_each=None),
    "sweep replace_each 1": lambda h, f: _sweep(h, replace_each=1),
    "sweep capacity 'no'": lambda h, f: _sweep(h, capacity="no"),
    "sweep capacity 0": lambda h, f: _sweep(h, capacity=0),
    "sweep capacity [True]": lambda h, f: _sweep(h, capacity=[True]),
    "sweep progress 'yes'": lambda h, f: _sweep(h, progress="yes"),
    "sweep chunk_size 0": lambda h, f: _sweep(h, chunk_size=0),
    "sweep chunk_size -1": lambda h, f: _sweep(h, chunk_size=-1),
    "sweep chunk_size 1.5": lambda h, f: _sweep(h, chunk_size=1.5),
    "sweep chunk_size '4'": lambda h, f: _sweep(h, chunk_size="4"),
    "sweep chunk_size True": lambda h, f: _sweep(h, chunk_size=True),
    "sweep chunk_size None": lambda h, f: _sweep(h, chunk_size=None),
    "sweep options 'x'": lambda h, f: _sweep(h, options="x"),
    "sweep held 'x'": lambda h, f: _sweep(h, held="x"),
    "sweep object_mass 'a'": lambda h, f: _sweep(h, object_mass="a"),
    "sweep object_mass -1": lambda h, f: _sweep(h, object_mass=-1.0),
    "sweep mu nan": lambda h, f: _sweep(h, mu=np.nan),
    "sweep mu 1j": lambda h, f: _sweep(h, mu=1j),
    "sweep edges 10^4": lambda h, f: _sweep(h, edges=10**4),
    "sweep unknown option": lambda h, f: _sweep(h, objektive="x"),
    "sweep client without recipe": lambda h, f: _sweep(h, client=object()),
    "sweep client 'tcp://127.0.0.1:1'": lambda h, f: _sweep(
        h, client="tcp://127.0.0.1:1", recipe=robots.available
    ),
    "sweep client object()": lambda h, f: _sweep(h, client=object(), recipe=robots.available),
    "sweep client 3": lambda h, f: _sweep(h, client=3, recipe=robots.available),
    "sweep recipe 'allegro'": lambda h, f: _sweep(h, recipe="allegro"),
    "sweep recipe 3": lambda h, f: _sweep(h, recipe=3),
    "sweep recipe robots.load (needs a name)": lambda h, f: _sweep(h, recipe=robots.load),
    "sweep recipe lambda x: x": lambda h, f: _sweep(h, recipe=lambda x: x),
    "sweep recipe unpicklable": lambda h, f: _sweep(h, recipe=_lock_recipe()),
    "map_chunks task 3": lambda h, f: dist.map_chunks(3, [()]),
    "map_chunks chunk_args 5": lambda h, f: dist.map_chunks(slice, 5),
    "map_chunks chunk_args 'ab'": lambda h, f: dist.map_chunks(slice, "ab"),
    "map_chunks chunks not tuples": lambda h, f: _gen_list(dist.map_chunks(slice, [1, 2])),
    "map_chunks progress 'no'": lambda h, f: dist.map_chunks(slice, [()], progress="no"),
    "map_chunks max_in_flight 0": lambda h, f: dist.map_chunks(slice, [()], max_in_flight=0),
    "map_chunks max_in_flight 'x'": lambda h, f: dist.map_chunks(slice, [()], max_in_flight="x"),
    "map_chunks sizes 'x'": lambda h, f: dist.map_chunks(slice, [()], sizes="x"),
    "map_chunks sizes [-1]": lambda h, f: dist.map_chunks(slice, [()], sizes=[-1]),
    "map_chunks client object()": lambda h, f: dist.map_chunks(slice, [()], client=object()),
    "map_chunks recipe 'x' on a client": lambda h, f: dist.map_chunks(
        slice, [()], client="x", recipe="x"
    ),
    "chunk_slices n -1": lambda h, f: dist.chunk_slices(-1, 4),
    "chunk_slices n 'x'": lambda h, f: dist.chunk_slices("x", 4),
    "chunk_slices size 0": lambda h, f: dist.chunk_slices(4, 0),
    "chunk_slices 10^20 chunks": lambda h, f: dist.chunk_slices(10**20, 1),
    "sweep 10^9 configurations in chunks of 1": lambda h, f: _sweep(
        h, np.broadcast_to(h.q_grasp, (10**9, 16)), chunk_size=1
    ),
    "chunked 10^8 grasps": lambda h, f: statics.evaluate_grasps_chunked(
        np.broadcast_to(np.eye(3)[:2][None], (10**8, 2, 3)),
        np.broadcast_to(np.eye(3)[:2][None], (10**8, 2, 3)),
    ),
    "check_recipe None": lambda h, f: dist.check_recipe(None),
    "check_recipe needs arguments": lambda h, f: dist.check_recipe(lambda a, b: a),
    "built of an unpicklable recipe": lambda h, f: dist.built(_lock_recipe()),
    "check_client 'tcp://x:1'": lambda h, f: dist.check_client("tcp://x:1"),
    "check_client None": lambda h, f: dist.check_client(None),
    "local_client 0": lambda h, f: dist.local_client(0),
    "local_client -1": lambda h, f: dist.local_client(-1),
    "local_client 10^6": lambda h, f: dist.local_client(10**6),
    "local_client '2'": lambda h, f: dist.local_client("2"),
    "local_client 2.0": lambda h, f: dist.local_client(2.0),
    "local_client True": lambda h, f: dist.local_client(True),
    "local_client None": lambda h, f: dist.local_client(None),
    "local_client timeout 0": lambda h, f: dist.local_client(1, timeout=0),
    "local_client timeout nan": lambda h, f: dist.local_client(1, timeout=np.nan),
    "local_client timeout 'x'": lambda h, f: dist.local_client(1, timeout="x"),
    "connect 'not an address'": lambda h, f: dist.connect("not an address"),
    "connect ''": lambda h, f: dist.connect(""),
    "connect None": lambda h, f: dist.connect(None),
    "connect 8786": lambda h, f: dist.connect(8786),
    "connect no port": lambda h, f: dist.connect("tcp://127.0.0.1"),
    "connect port 0": lambda h, f: dist.connect("tcp://127.0.0.1:0"),
    "connect port 99999": lambda h, f: dist.connect("tcp://127.0.0.1:99999"),
    "connect port 'http'": lambda h, f: dist.connect("tcp://127.0.0.1:http"),
    "connect scheme http": lambda h, f: dist.connect("http://127.0.0.1:8786"),
    "connect spaces": lambda h, f: dist.connect("tcp://127.0.0.1: 8786"),
    "connect 10^4 characters": lambda h, f: dist.connect("tcp://" + "a" * 10**4 + ":1"),
    "connect timeout 0": lambda h, f: dist.connect("tcp://127.0.0.1:1", timeout=0),
    "connect timeout -1": lambda h, f: dist.connect("tcp://127.0.0.1:1", timeout=-1),
    "connect timeout inf": lambda h, f: dist.connect("tcp://127.0.0.1:1", timeout=np.inf),
    "connect timeout 10^6": lambda h, f: dist.connect("tcp://127.0.0.1:1", timeout=1e6),
    "connect timeout '1'": lambda h, f: dist.connect("tcp://127.0.0.1:1", timeout="1"),
    "connect refused (0.5 s)": lambda h, f: dist.connect("tcp://127.0.0.1:1", timeout=0.5),
    "read_trajectory FIFO": lambda h, f: _read(f, "fifo.csv", h),
    "read_trajectory /dev/zero": lambda h, f: read_trajectory("/dev/zero", h.model, h.q_grasp),
    "read_trajectory /dev/null": lambda h, f: read_trajectory("/dev/null", h.model, h.q_grasp),
    "read_trajectory /dev/null.npy": lambda h, f: read_trajectory(
        Path("/dev/null"), h.model, h.q_grasp
    ),
    "read_trajectory folder": lambda h, f: _read(f, "folder.csv", h),
    "read_trajectory missing": lambda h, f: read_trajectory(
        f["root"] / "missing.csv", h.model, h.q_grasp
    ),
    "read_trajectory path None": lambda h, f: read_trajectory(None, h.model, h.q_grasp),
    "read_trajectory path 3": lambda h, f: read_trajectory(3, h.model, h.q_grasp),
    "read_trajectory path ''": lambda h, f: read_trajectory("", h.model, h.q_grasp),
    "read_trajectory over 1 GiB": lambda h, f: _read(f, "sparse.csv", h),
    "read_trajectory model None": lambda h, f: read_trajectory(f["good.csv"], None, h.q_grasp),
    "read_trajectory model 'allegro'": lambda h, f: read_trajectory(
        f["good.csv"], "allegro", h.q_grasp
    ),
    "read_trajectory q_default short": lambda h, f: read_trajectory(
        f["good.csv"], h.model, h.q_grasp[:3]
    ),
    "read_trajectory q_default strings": lambda h, f: read_trajectory(
        f["good.csv"], h.model, ["a"] * 16
    ),
    "read_trajectory q_default nan": lambda h, f: read_trajectory(
        f["good.csv"], h.model, np.full(16, np.nan)
    ),
    **{
        f"read_trajectory {name}": (lambda n: lambda h, f: _read(f, n, h))(name)
        for name in (
            "empty.csv",
            "spaces.csv",
            "header_only.csv",
            "blank_row.csv",
            "nan.csv",
            "inf.csv",
            "overflow.csv",
            "word.csv",
            "empty_cell.csv",
            "complex.csv",
            "ragged.csv",
            "unknown.csv",
            "twice.csv",
            "long_name.csv",
            "huge_field.csv",
            "nul.csv",
            "latin1.csv",
            "binary.csv",
            "utf16.csv",
            "complex.npy",
            "strings.npy",
            "bools.npy",
            "wide.npy",
            "cube.npy",
            "empty.npy",
            "scalar.npy",
            "nan.npy",
            "structured.npy",
            "objects.npy",
            "truncated.npy",
            "text.npy",
            "lying.npy",
        )
    },
    "read_trajectory NUL in the path": lambda h, f: read_trajectory("q\0.csv", h.model, h.q_grasp),
    "read_trajectory a 300-character name": lambda h, f: read_trajectory(
        f["root"] / ("q" * 300 + ".csv"), h.model, h.q_grasp
    ),
    "read_trajectory a folder of 300 characters": lambda h, f: read_trajectory(
        f["root"] / ("d" * 300) / "q.csv", h.model, h.q_grasp
    ),
    "write_result_csv NUL in the path": lambda h, f: write_result_csv("r\0.csv", _tiny(h)),
    "write_result_csv a 300-character name": lambda h, f: write_result_csv(
        f["root"] / ("r" * 300 + ".csv"), _tiny(h)
    ),
    "trajectory_plot a 300-character name": lambda h, f: trajectory_plot(
        _tiny(h), f["root"] / ("p" * 300 + ".png")
    ),
    "sweep of a trajectory outside the limits": lambda h, f: statics.sweep(
        h, _read(f, "outside.csv", h).Q
    ),
    "write_result_csv result None": lambda h, f: write_result_csv(f["root"] / "r.csv", None),
    "write_result_csv result 'x'": lambda h, f: write_result_csv(f["root"] / "r.csv", "x"),
    "write_result_csv folder": lambda h, f: write_result_csv(f["folder.csv"], _tiny(h)),
    "write_result_csv missing folder": lambda h, f: write_result_csv(
        f["root"] / "no" / "r.csv", _tiny(h)
    ),
    "write_result_csv /dev/full": lambda h, f: write_result_csv("/dev/full", _tiny(h)),
    "write_result_csv FIFO": lambda h, f: write_result_csv(f["fifo.csv"], _tiny(h)),
    "write_result_csv path None": lambda h, f: write_result_csv(None, _tiny(h)),
    "write_result_csv time short": lambda h, f: write_result_csv(
        f["root"] / "r.csv", _tiny(h), np.zeros(1)
    ),
    "write_result_csv time strings": lambda h, f: write_result_csv(
        f["root"] / "r.csv", _tiny(h), ["a", "b"]
    ),
    "write_result_csv Q shape": lambda h, f: write_result_csv(
        f["root"] / "r.csv", _tiny(h), None, np.zeros((2, 3)), ["joint_0.0"], h.model
    ),
    "write_result_csv unknown joint": lambda h, f: write_result_csv(
        f["root"] / "r.csv", _tiny(h), None, _Q(h), ["joint_0.O"], h.model
    ),
    "write_result_csv model 'x'": lambda h, f: write_result_csv(
        f["root"] / "r.csv", _tiny(h), None, _Q(h), ["joint_0.0"], "x"
    ),
    "read_result_csv FIFO": lambda h, f: read_result_csv(f["fifo.csv"]),
    "read_result_csv missing": lambda h, f: read_result_csv(f["root"] / "missing.csv"),
    "read_result_csv binary": lambda h, f: read_result_csv(f["binary.csv"]),
    "read_result_csv empty": lambda h, f: read_result_csv(f["empty.csv"]),
    "read_result_csv ragged": lambda h, f: read_result_csv(f["ragged.csv"]),
    "trajectory_plot folder": lambda h, f: trajectory_plot(_tiny(h), f["folder.csv"]),
    "trajectory_plot missing folder": lambda h, f: trajectory_plot(
        _tiny(h), f["root"] / "no" / "p.png"
    ),
    "trajectory_plot .pdf": lambda h, f: trajectory_plot(_tiny(h), f["root"] / "p.pdf"),
    "trajectory_plot no suffix": lambda h, f: trajectory_plot(_tiny(h), f["root"] / "plot"),
    "trajectory_plot /dev/full": lambda h, f: trajectory_plot(_tiny(h), "/dev/full"),
    "trajectory_plot None": lambda h, f: trajectory_plot(_tiny(h), None),
    "workspace_plot folder": lambda h, f: workspace_plot(_tiny(h), f["folder.csv"]),
    "workspace_plot .svg": lambda h, f: workspace_plot(_tiny(h), f["root"] / "w.svg"),
    "workspace_plot FIFO": lambda h, f: workspace_plot(_tiny(h), f["fifo.csv"]),
    "chunked strings": lambda h, f: statics.evaluate_grasps_chunked(
        np.full((2, 4, 3), "a"), np.ones((2, 4, 3))
    ),
    "chunked list of strings": lambda h, f: statics.evaluate_grasps_chunked(
        [[["a", "b", "c"]]], [[[0, 0, 1]]]
    ),
    "chunked ragged": lambda h, f: statics.evaluate_grasps_chunked(
        [[[0, 0, 1], [0, 1]]], [[[0, 0, 1], [0, 0, 1]]]
    ),
    "chunked complex": lambda h, f: statics.evaluate_grasps_chunked(
        np.ones((2, 4, 3)) + 1j, np.ones((2, 4, 3))
    ),
    "chunked booleans": lambda h, f: statics.evaluate_grasps_chunked(
        np.ones((2, 4, 3), dtype=bool), np.ones((2, 4, 3))
    ),
    "chunked None": lambda h, f: statics.evaluate_grasps_chunked(None, None),
    "chunked N = 0": lambda h, f: statics.evaluate_grasps_chunked(
        np.zeros((0, 4, 3)), np.zeros((0, 4, 3))
    ),
    "chunked k = 0": lambda h, f: statics.evaluate_grasps_chunked(
        np.zeros((2, 0, 3)), np.zeros((2, 0, 3))
    ),
    "chunked shapes": lambda h, f: statics.evaluate_grasps_chunked(
        np.ones((2, 4, 3)), np.ones((2, 3, 3))
    ),
    "chunked nan in shard 2": lambda h, f: statics.evaluate_grasps_chunked(
        *_nan_grasps(), chunk_size=2
    ),
    "chunked mu 'a'": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), mu="a"
    ),
    "chunked edges 10^4": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), edges=10**4
    ),
    "chunked model 'x'": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), model="x"
    ),
    "chunked length -1": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), length=-1.0
    ),
    "chunked chunk_size 0": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), chunk_size=0
    ),
    "chunked progress 'no'": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), progress="no"
    ),
    "chunked client object()": lambda h, f: statics.evaluate_grasps_chunked(
        *random_sphere_grasps(2, 4, 0), client=object()
    ),
    "chunked 100 contacts": lambda h, f: statics.evaluate_grasps_chunked(
        np.ones((2, 100, 3)), np.ones((2, 100, 3))
    ),
}


def _nan_grasps() -> tuple[np.ndarray, np.ndarray]:
    points, normals = random_sphere_grasps(5, 4, 0)
    normals[3, 1, 2] = np.nan
    return points, normals


@pytest.mark.parametrize("case", sorted(SWEEP_TYPED))
def test_bad_sweep_trajectory_dask_and_output_input_is_a_typed_error(case, hand, traj):
    error = _error_of(lambda: SWEEP_TYPED[case](hand, traj))
    assert error is not None, f"{case}: accepted silently"
    assert isinstance(error, StaticsError), f"{case}: {type(error).__name__}: {error}"
    message = str(error)
    assert "\n" not in message and len(message) < 600, message
    leftovers = [p.name for p in traj["root"].iterdir() if p.name.startswith(".")]
    assert not leftovers, leftovers  # no temporary file stays behind
    assert not (traj["root"] / "r.csv").exists() and not (traj["root"] / "no").exists()


def test_sweep_errors_name_the_row_and_the_file(hand, traj):
    error = _error_of(lambda: _sweep(hand, _with(hand, 2, 3, np.nan), chunk_size=1))
    assert "Q[2:3]" in str(error), error
    error = _error_of(lambda: _sweep(hand, _with(hand, 2, 0, 100.0)))
    assert "Q[2]" in str(error) and "joint_0.0" in str(error), error
    error = _error_of(lambda: _read(traj, "word.csv", hand))
    assert "row 2" in str(error) and "'abc'" in str(error), error
    error = _error_of(lambda: _read(traj, "nan.npy", hand))
    assert "row 0" in str(error), error
    error = _error_of(lambda: _read(traj, "lying.npy", hand))
    assert isinstance(error, statics.ResourceLimitError) and "1000000000" in str(error), error
    error = _error_of(lambda: _read(traj, "sparse.csv", hand))
    assert isinstance(error, statics.ResourceLimitError) and str(MAX_INPUT_FILE_BYTES) in str(error)
    error = _error_of(lambda: _sweep(hand, np.broadcast_to(hand.q_grasp, (10**9, 16))))
    assert isinstance(error, statics.ResourceLimitError) and "2 GiB" in str(error), error
    error = _error_of(lambda: _read(traj, "long_name.csv", hand))
    assert len(str(error)) < 600, error


#: name -> call (hand, trajectory files) that must give the right answer.
SWEEP_CORRECT: dict[str, Callable[[robots.Assembly, dict[str, Path]], bool]] = {
    "Q of integers equals Q of floats": lambda h, f: np.array_equal(
        _sweep(h, np.ones((2, 16), dtype=int), _held(h), allow_outside_limits=True).margin,
        _sweep(h, np.ones((2, 16)), _held(h), allow_outside_limits=True).margin,
    ),
    "Q float32 equals float64": lambda h, f: np.array_equal(
        _sweep(h, _Q(h).astype(np.float32)).utilisation,
        _sweep(h, _Q(h).astype(np.float32).astype(float)).utilisation,
    ),
    "Q as nested lists": lambda h, f: np.array_equal(
        _sweep(h, _Q(h).tolist()).utilisation, _sweep(h, _Q(h)).utilisation
    ),
    "flags as numpy bools": lambda h, f: _sweep(h, capacity=np.bool_(False)).capacity is None,
    "chunk_size np.int64 and 10^9": lambda h, f: np.array_equal(
        _sweep(h, chunk_size=np.int64(1)).margin, _sweep(h, chunk_size=10**9).margin
    ),
    "a CSV with a byte-order mark": lambda h, f: (
        read_trajectory(_bom(f), h.model, h.q_grasp).Q[0, 0] == 0.25
    ),
    "a good NPY": lambda h, f: _read(f, "good.npy", h).Q.shape == (3, 16),
    "a CSV of the time only": lambda h, f: _only_time(f, h),
    "recipe check accepts a partial": lambda h, f: isinstance(
        dist.check_recipe(__import__("functools").partial(robots.load, "allegro")), dist.Recipe
    ),
    "built runs a recipe once": lambda h, f: (
        dist.built(_Counter(), b"x") is dist.built(_Counter(), b"x")
    ),
    "check_address host:port": lambda h, f: (
        dist.check_address("a", "127.0.0.1:8786") == "127.0.0.1:8786"
    ),
    "check_address IPv6": lambda h, f: (
        dist.check_address("a", "tcp://[::1]:8786") == "tcp://[::1]:8786"
    ),
    "map_chunks here keeps the order": lambda h, f: (
        list(dist.map_chunks(slice, [(1,), (2,)], local=0)) == [slice(0, 1), slice(0, 2)]
    ),
    "write_result_csv to a 250-character name": lambda h, f: _long_name(f, h),
    "write_result_csv to os.devnull": lambda h, f: (
        str(write_result_csv("/dev/null", _tiny(h))) == "/dev/null"
    ),
}


class _Counter:
    """A recipe whose builds can be told apart."""

    def __call__(self) -> object:
        return object()


def _long_name(f: dict[str, Path], h: robots.Assembly) -> bool:
    """A name of 250 characters (the most a folder takes is 255): written, and its
    temporary file's longer name did not stand in the way."""
    path = write_result_csv(f["root"] / ("n" * 246 + ".csv"), _tiny(h))
    written = len(read_result_csv(path)["index"]) == 2
    path.unlink()
    return written


def _bom(f: dict[str, Path]) -> Path:
    path = f["root"] / "bom.csv"
    path.write_bytes("joint_0.0\n0.25\n".encode("utf-8-sig"))
    return path


def _only_time(f: dict[str, Path], h: robots.Assembly) -> bool:
    path = f["root"] / "time_only.csv"
    path.write_text("time\n0\n0.5\n")
    trajectory = read_trajectory(path, h.model, h.q_grasp)
    return trajectory.Q.shape == (2, 16) and list(trajectory.time) == [0.0, 0.5]


@pytest.mark.parametrize("case", sorted(SWEEP_CORRECT))
def test_edge_sweep_input_gives_the_correct_answer(case, hand, traj):
    assert SWEEP_CORRECT[case](hand, traj), case


def _sweep_cli_cases(f: dict[str, Path]) -> dict[str, list[str]]:
    root, good = f["root"], str(f["good.csv"])
    base = ["sweep", "--robot", "allegro", "--q-file", good, "--no-progress"]
    samples = ["sweep", "--robot", "ur5_allegro", "--no-progress", "--samples"]
    cases = {
        f"--q-file {name}": ["sweep", "--robot", "allegro", "--q-file", str(f[name])]
        for name in (
            "fifo.csv",
            "folder.csv",
            "sparse.csv",
            "empty.csv",
            "nul.csv",
            "latin1.csv",
            "binary.csv",
            "utf16.csv",
            "complex.npy",
            "strings.npy",
            "bools.npy",
            "objects.npy",
            "structured.npy",
            "lying.npy",
            "truncated.npy",
            "text.npy",
            "outside.csv",
            "huge_field.csv",
        )
    }
    return cases | {
        "--q-file /dev/zero": ["sweep", "--q-file", "/dev/zero"],
        "--q-file missing": ["sweep", "--q-file", str(root / "missing.csv")],
        "--out folder": [*base, "--out", str(f["folder.csv"])],
        "--out missing folder": [*base, "--out", str(root / "no" / "r.csv")],
        "--out /dev/full": [*base, "--out", "/dev/full"],
        "--out FIFO": [*base, "--out", str(f["fifo.csv"])],
        "--out onto --q-file": [*base, "--out", good],
        "--out a 300-character name": [*base, "--out", str(root / ("o" * 300 + ".csv"))],
        "--q-file a 300-character name": ["sweep", "--q-file", str(root / ("q" * 300))],
        "--plot folder": [*base, "--plot", str(f["folder.csv"])],
        "--plot without .png": [*base, "--plot", str(root / "plot")],
        "--plot .pdf": [*base, "--plot", str(root / "plot.pdf")],
        "--plot /dev/full": [*base, "--plot", "/dev/full"],
        "--plot missing folder": [*base, "--plot", str(root / "no" / "p.png")],
        "--out and --plot one file": [
            *base,
            "--out",
            str(root / "x.png"),
            "--plot",
            str(root / "x.png"),
        ],
        "--samples 0": [*samples, "0"],
        "--samples -3": [*samples, "-3"],
        "--samples 10^12": [*samples, "1000000000000"],
        "--samples 10^7": [*samples, "10000000"],
        "--samples 10^6 --chunk-size 10^9": [*samples, "1000000", "--chunk-size", "1000000000"],
        "--samples 10^6 --replace-each": [*samples, "3000000", "--replace-each"],
        "--seed -1": [*samples, "3", "--seed", "-1"],
        "--seed 2^64": [*samples, "3", "--seed", str(2**64)],
        "--chunk-size 0": [*base, "--chunk-size", "0"],
        "--chunk-size -5": [*base, "--chunk-size", "-5"],
        "--joints unknown": [*samples, "3", "--joints", "elbow"],
        "--mass -1": [*base, "--mass", "-1"],
        "--mass inf": [*base, "--mass", "inf"],
        "--mu nan": [*base, "--mu", "nan"],
        "--edges 2": [*base, "--edges", "2"],
        "--robot nope": ["sweep", "--robot", "nope", "--q-file", good],
        "--workers 0": [*base, "--workers", "0"],
        "--workers -1": [*base, "--workers", "-1"],
        "--workers 10^6": [*base, "--workers", "1000000"],
        "--timeout 0": [*base, "--timeout", "0"],
        "--timeout -1": [*base, "--timeout", "-1"],
        "--timeout nan": [*base, "--timeout", "nan"],
        "--timeout inf": [*base, "--timeout", "inf"],
        "--timeout 1e9": [*base, "--timeout", "1e9"],
        "--scheduler 'not an address'": [*base, "--scheduler", "not an address"],
        "--scheduler ''": [*base, "--scheduler", ""],
        "--scheduler no port": [*base, "--scheduler", "tcp://127.0.0.1"],
        "--scheduler port 70000": [*base, "--scheduler", "tcp://127.0.0.1:70000"],
        "--scheduler http://": [*base, "--scheduler", "http://127.0.0.1:8786"],
        "--scheduler refused": [*base, "--scheduler", "tcp://127.0.0.1:1", "--timeout", "0.5"],
        "evaluate --timeout 0": ["evaluate", "--random", "3", "--timeout", "0"],
        "evaluate --workers 0": ["evaluate", "--random", "3", "--workers", "0"],
        "evaluate --workers 10^6": ["evaluate", "--random", "3", "--workers", "1000000"],
        "evaluate --scheduler junk": ["evaluate", "--random", "3", "--scheduler", "x y"],
        "evaluate --scheduler refused": [
            "evaluate",
            "--random",
            "3",
            "--scheduler",
            "tcp://127.0.0.1:1",
            "--timeout",
            "0.5",
        ],
        "evaluate --grasps FIFO": ["evaluate", "--grasps", str(f["fifo.csv"])],
        "evaluate --grasps /dev/zero": ["evaluate", "--grasps", "/dev/zero"],
        "evaluate --grasps over 1 GiB": ["evaluate", "--grasps", str(f["sparse.csv"])],
        "evaluate --json FIFO": ["evaluate", "--random", "3", "--json", str(f["fifo.csv"])],
        "evaluate --json onto --grasps": [
            "evaluate",
            "--grasps",
            good,
            "--json",
            good,
        ],
        "evaluate --chunk-size 0 (checked first)": [
            "evaluate",
            "--random",
            "3",
            "--chunk-size",
            "0",
            "--workers",
            "1",
        ],
        "evaluate --gamma -1": ["evaluate", "--random", "3", "--gamma", "-1"],
        "budget --json FIFO": ["budget", "--robot", "allegro", "--json", str(f["fifo.csv"])],
        "budget --json and --html one file": [
            "budget",
            "--robot",
            "allegro",
            "--json",
            str(root / "b.html"),
            "--html",
            str(root / "b.html"),
        ],
    }


SWEEP_CLI_CASE_NAMES = sorted(_sweep_cli_cases(collections.defaultdict(lambda: Path("x"))))


@pytest.mark.parametrize("case", SWEEP_CLI_CASE_NAMES)
def test_cli_bad_sweep_input_exits_2_with_one_line(case, traj, capsys):
    argv = _sweep_cli_cases(traj)[case]
    if "--no-progress" not in argv and argv[0] != "budget":
        argv = [*argv, "--no-progress"]
    status = main(argv)
    err = capsys.readouterr().err.strip()
    assert status == 2, (case, status, err)
    assert len(err.splitlines()) == 1 and err.startswith("statics "), err
    root = traj["root"]
    assert not (root / "no").exists() and not (root / "x.png").exists()
    assert not (root / "b.html").exists() and not (root / "plot").exists()
    assert not [p.name for p in root.iterdir() if p.name.startswith(".")]
    assert traj["good.csv"].read_text() == "joint_0.0,t\n0.1,0\n"  # never replaced


#: Values that a sweep's flags, sizes and recipes may be given by mistake.
JUNK = st.one_of(
    st.none(),
    st.text(max_size=4),
    st.binary(max_size=4),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(max_magnitude=10),
    st.lists(st.integers(0, 2), max_size=2),
    st.sampled_from([object(), {}, (), b"", "tcp://127.0.0.1:1", np.float64(1.0), np.int8(3)]),
)


@given(replace_each=JUNK, capacity=JUNK, progress=JUNK, chunk_size=JUNK, recipe=JUNK)
def test_random_sweep_flags_are_refused_with_a_typed_error(
    hand, replace_each, capacity, progress, chunk_size, recipe
):
    flags_ok = all(isinstance(v, bool) for v in (replace_each, capacity, progress))
    size_ok = isinstance(chunk_size, (int, np.integer)) and not isinstance(chunk_size, bool)
    if flags_ok and size_ok and chunk_size >= 1 and recipe is None:
        return  # a valid call: the tables above check those
    error = _error_of(
        lambda: statics.sweep(
            hand,
            _Q(hand, 1),
            replace_each=replace_each,
            capacity=capacity,
            progress=progress,
            chunk_size=chunk_size,
            recipe=recipe,
        )
    )
    assert isinstance(error, StaticsError), repr(error)


@given(
    rows=st.integers(0, 3),
    columns=st.sampled_from([0, 1, 15, 16, 17]),
    fill=st.sampled_from(
        [0.0, np.nan, np.inf, -np.inf, 1e300, 100.0, "a", None, 1j, True, 3, np.float32(0.1)]
    ),
    extra=st.integers(1, 3),
)
def test_random_configuration_arrays_give_arrays_or_typed_errors(hand, rows, columns, fill, extra):
    Q = np.full((rows, columns) + (extra,) * (extra == 3), fill, dtype=object)
    for value in (Q, Q.tolist()):
        try:
            result = statics.sweep(hand, value, capacity=False)
        except StaticsError:
            continue
        # accepted: then it was a valid (N, 16) array of real numbers within the limits
        assert Q.shape == (rows, 16) and rows >= 1, Q.shape
        assert result.status.shape == (rows,)


@given(
    argv=st.lists(
        st.sampled_from(
            [
                "--chunk-size",
                "--timeout",
                "--mass",
                "--mu",
                "--edges",
                "--seed",
                "--scheduler",
                "-1",
                "0",
                "nan",
                "inf",
                "1e300",
                "abc",
                "2",
                "tcp://127.0.0.1",
                "--replace-each",
                "--allow-outside-limits",
            ]
        ),
        max_size=5,
    )
)
def test_random_sweep_options_exit_0_1_or_2(traj, argv):
    out, err = io.StringIO(), io.StringIO()
    command = ["sweep", "--robot", "allegro", "--q-file", str(traj["good.csv"]), "--no-progress"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main([*command, *argv])
        except SystemExit as exit_:  # argparse's own refusal of an option
            status = exit_.code
    assert status in (0, 1, 2), err.getvalue()
    assert "Traceback" not in err.getvalue()
    if status == 2 and "usage:" not in err.getvalue():
        assert len(err.getvalue().strip().splitlines()) == 1, err.getvalue()
