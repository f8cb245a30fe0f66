"""Robot specs: round trip against the former Python builders, every built-in robot and the
example specs against Pinocchio's rnea, equilibrium and the default budget, the two-handed G1
hold, and bad specs (each a typed one-line error naming the file, the key and what is
allowed; on the command line exit 2, never a traceback).

The bad specs are variants of the so101 spec. Those caught before any model is loaded cost
a TOML parse; the others load so101 from example-robot-data, which is parsed once per
process (robots.sources), so each variant costs a model copy.
"""

import os

import numpy as np
import pinocchio as pin
import pytest
from specfiles import SMALL_URDF, spec_of, to_toml, write

import robots
import statics
from robots.spec import SPECS_DIR, URDF_FALLBACK
from robots.tables import MAX_SPEC_BYTES
from statics.cli.main import main
from statics.exceptions import InvalidValueError, SpecError, StaticsError, UnknownNameError
from statics.manipulator.budget import BudgetStatus, torque_budget
from statics.manipulator.torques import torque_map
from statics.types import HeldObject

EXAMPLE = SPECS_DIR / "examples" / "kinova_allegro.toml"
#: The example specs, each loaded once in this module.
EXAMPLES = ("kinova_allegro", "ur5_allegro_ceiling", "trifinger", "ur3_fork")
ROBOTS = (*robots.available(), *EXAMPLES)

#: Captured from the Python builders that the spec files replaced: model dims (nq, nv,
#: njoints, nframes, collision and visual geometries), effort limits, q_grasp, q_open and
#: each fingertip's frame, world position and contact z axis at q_grasp.
BUILDER_REFERENCE = {
    "panda": {
        "dims": (9, 9, 10, 28, 17, 11),
        "effort_limits": [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0, 70.0, 70.0],
        "q_grasp": [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398, 0.025, 0.025],
        "q_open": [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398, 0.04, 0.04],
        "tips": {
            "left": (
                "left_pad",
                [0.30687087958051784, -0.02497999999999994, 0.4866256456608706],
                [-1.6339744740578865e-07, 0.9999999999999866, 1.5032251214196907e-11],
            ),
            "right": (
                "right_pad",
                [0.3068708714171814, 0.0249799999999994, 0.4866256456616216],
                [1.6339744740578865e-07, -0.9999999999999866, -1.5032251214196907e-11],
            ),
        },
    },
    "allegro": {
        "dims": (16, 16, 17, 42, 21, 21),
        "effort_limits": [
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
        ],
        "q_grasp": [
            -0.254,
            0.333,
            0.769,
            0.941,
            1.24,
            0.601,
            0.733,
            0.602,
            -0.006,
            0.368,
            0.645,
            0.806,
            0.227,
            0.359,
            0.88,
            1.041,
        ],
        "q_open": [
            -0.254,
            0.0,
            0.0,
            0.0,
            1.24,
            0.601,
            0.0,
            0.0,
            -0.006,
            0.0,
            0.0,
            0.0,
            0.227,
            0.0,
            0.0,
            0.0,
        ],
        "tips": {
            "index": (
                "link_3.0_tip",
                [0.07325839559891881, 0.030884849414987592, 0.07247783136319344],
                [0.861994283951462, -0.26257106661052687, -0.43361537036181796],
            ),
            "middle": (
                "link_7.0_tip",
                [0.07788635365923759, -0.00046732372985364276, 0.08125123115096777],
                [0.9693378282521622, -0.005816096762841632, -0.24566307768532708],
            ),
            "ring": (
                "link_11.0_tip",
                [0.0736020837433629, -0.03197446359490232, 0.06178156523335017],
                [0.7394123407962374, 0.22689877552543325, -0.6338661814163049],
            ),
            "thumb": (
                "link_15.0_tip",
                [0.09724573998630513, 0.011655890377504956, -0.00989275931475899],
                [0.39953112909667815, -0.3725487182265496, 0.8376051154514806],
            ),
        },
    },
    "ur5_allegro": {
        "dims": (22, 22, 23, 63, 29, 28),
        "effort_limits": [
            150.0,
            150.0,
            150.0,
            28.0,
            28.0,
            28.0,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
            0.7,
        ],
        "q_grasp": [
            0.118,
            -1.621,
            1.922,
            -0.302,
            1.689,
            1.571,
            -0.254,
            0.333,
            0.769,
            0.941,
            1.24,
            0.601,
            0.733,
            0.602,
            -0.006,
            0.368,
            0.645,
            0.806,
            0.227,
            0.359,
            0.88,
            1.041,
        ],
        "q_open": [
            0.118,
            -1.621,
            1.922,
            -0.302,
            1.689,
            1.571,
            -0.254,
            0.0,
            0.0,
            0.0,
            1.24,
            0.601,
            0.0,
            0.0,
            -0.006,
            0.0,
            0.0,
            0.0,
            0.227,
            0.0,
            0.0,
            0.0,
        ],
        "tips": {
            "index": (
                "link_3.0_tip",
                [0.5232198963561085, 0.18080185879675528, 0.42285276343014244],
                [0.8623710487998696, -0.2626072993428135, -0.4328435982242165],
            ),
            "middle": (
                "link_7.0_tip",
                [0.5278327618658056, 0.14944592529378042, 0.43162067119053554],
                [0.9695801120400491, -0.0059346251406151695, -0.244702240612641],
            ),
            "ring": (
                "link_11.0_tip",
                [0.5235614202880721, 0.1179459180927568, 0.41213662875593704],
                [0.7400875994055156, 0.22695184169254762, -0.6330586124195313],
            ),
            "thumb": (
                "link_15.0_tip",
                [0.5472851182035915, 0.16159448803926205, 0.34049985351753115],
                [0.3986233277346441, -0.3728992942795264, 0.8378815900302319],
            ),
        },
    },
}


@pytest.fixture(scope="module")
def every(assemblies) -> dict[str, robots.Assembly]:
    """The built-in assemblies and the example specs, by name."""
    return assemblies | {
        name: robots.load(SPECS_DIR / "examples" / f"{name}.toml") for name in EXAMPLES
    }


@pytest.mark.parametrize("name", ["panda", "allegro", "ur5_allegro"])
def test_spec_equals_the_former_python_builder(assemblies, name):
    reference = BUILDER_REFERENCE[name]
    assembly = assemblies[name]
    model = assembly.model
    dims = (model.nq, model.nv, model.njoints, model.nframes)
    dims += (assembly.collision_model.ngeoms, assembly.visual_model.ngeoms)
    assert dims == reference["dims"]
    for key in ("effort_limits", "q_grasp", "q_open"):
        np.testing.assert_array_equal(getattr(assembly, key), reference[key])
    data = model.createData()
    pin.framesForwardKinematics(model, data, assembly.q_grasp)
    assert [tip.name for tip in assembly.fingertips] == list(reference["tips"])
    for tip in assembly.fingertips:
        frame, p_world, z_world = reference["tips"][tip.name]
        assert tip.frame == frame
        np.testing.assert_allclose(data.oMf[tip.frame_id].translation, p_world, atol=1e-12)
        np.testing.assert_allclose(data.oMf[tip.frame_id].rotation[:, 2], z_world, atol=1e-12)
    assert not any(source.startswith(URDF_FALLBACK) for source in assembly.limits_source)


def test_spec_round_trips_through_a_mapping(assemblies):
    """The same spec as a mapping (mesh paths unchanged) builds the same robot."""
    again = robots.from_spec(spec_of("ur5_allegro"), name="copy")
    original = assemblies["ur5_allegro"]
    assert again.name == "copy"
    np.testing.assert_array_equal(again.effort_limits, original.effort_limits)
    assert again.limits_source == original.limits_source
    for a, b in zip(again.model.frames, original.model.frames):
        assert a.name == b.name and a.placement.isApprox(b.placement, 1e-15)


def test_available_lists_the_built_ins_and_register_adds_one(every, monkeypatch):
    assert robots.available()[:6] == ("panda", "allegro", "ur5_allegro", "so101", "z1", "g1_dex3")
    monkeypatch.setattr(robots, "_registry", dict(robots._registry))  # restored after the test
    robots.register("kinova_allegro_test", EXAMPLE)
    assert "kinova_allegro_test" in robots.available()
    loaded = robots.load("kinova_allegro_test")
    assert loaded.name == "kinova_allegro_test"
    np.testing.assert_array_equal(loaded.q_grasp, every["kinova_allegro"].q_grasp)
    with pytest.raises(statics.InvalidValueError):
        robots.register("panda", EXAMPLE)


def random_reactions(assembly, rng):
    """Contacts of the default placement, fixed on their links, with random forces f (k, 6)."""
    contacts = assembly.place_object(assembly.q_grasp).contacts
    return contacts, rng.normal(size=(len(contacts), 6))


@pytest.mark.parametrize("name", ROBOTS)
def test_torques_equal_rnea_with_the_reactions_at_20_random_configurations(every, name):
    """tau = g(q) + sum J_i^T F_i equals rnea(q, 0, 0, fext) with -F_i on the finger links."""
    assembly = every[name]
    model = assembly.model
    data = model.createData()
    rng = np.random.default_rng(7)
    contacts, forces = random_reactions(assembly, rng)
    basis = np.eye(6)
    for _ in range(20):
        q = pin.randomConfiguration(model)
        T = torque_map(
            model,
            data,
            q,
            [c.frame_id for c in contacts],
            [c.fMc for c in contacts],
            [basis] * len(contacts),
        )
        g = pin.computeGeneralizedGravity(model, data, q)
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        for c, F in zip(contacts, forces):
            frame = model.frames[c.frame_id]
            fext[frame.parentJoint] += frame.placement.act(c.fMc.act(pin.Force(-F)))
        zero = np.zeros(model.nv)
        expected = pin.rnea(model, model.createData(), q, zero, zero, fext)
        np.testing.assert_allclose(g + T @ forces.ravel(), expected, atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_default_budget_holds_and_balances_the_object_in_the_world(every, name):
    assembly = every[name]
    mass = 0.3
    # The rigid fork holds only with a squeeze that no joint makes (tests/test_passive.py).
    passive = "allow" if name == "ur3_fork" else "exclude"
    b = torque_budget(assembly, assembly.q_grasp, object_mass=mass, passive_internal_forces=passive)
    assert b.status is BudgetStatus.OK, (b.status, b.most_loaded_joint)
    basis = statics.ContactModel.SOFT_FINGER.basis
    total = sum(c.wMc.act(pin.Force(basis @ c.force)).vector for c in b.contacts)
    weight = pin.Force(mass * assembly.model.gravity.linear, np.zeros(3))
    weight_w = pin.SE3(np.eye(3), b.held.wMo.translation).act(weight).vector
    np.testing.assert_allclose(total + weight_w, 0.0, atol=1e-8)
    assert len(b.limits_source) == assembly.model.nv


def test_new_robots_cite_their_limits(every):
    so101 = every["so101"]
    np.testing.assert_array_equal(so101.effort_limits, 2.94)
    assert all("STS3215" in source for source in so101.limits_source)
    for name in ("z1", "g1_dex3"):  # no datasheet found: the URDF's values, flagged
        assembly = every[name]
        assert all(source == URDF_FALLBACK for source in assembly.limits_source)
        np.testing.assert_array_equal(
            assembly.effort_limits, np.asarray(assembly.model.effortLimit)
        )
    kinova = every["kinova_allegro"]
    assert kinova.limits_source[:6] == (URDF_FALLBACK,) * 6
    np.testing.assert_array_equal(kinova.effort_limits[6:], 0.7)


def test_g1_upper_body_has_the_legs_and_pelvis_locked(every):
    g1 = every["g1_dex3"]
    names = list(g1.model.names)[1:]
    assert g1.model.nq == g1.model.nv == 31
    assert not any(("hip" in n or "knee" in n or "ankle" in n) for n in names)
    assert "root_joint" not in names
    assert names[:3] == ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]


def arm_load(budget, side: str) -> float:
    """Sum of |tau_grasp| over one arm's joints (shoulder to wrist) [N m]."""
    return float(
        sum(
            abs(t)
            for name, t in zip(budget.joint_names, budget.tau_grasp)
            if name.startswith(side) and "hand" not in name
        )
    )


def test_both_hands_hold_one_box_in_one_grasp_map(every):
    g1 = every["g1_dex3"]
    b = torque_budget(g1, g1.q_grasp, object_mass=0.5)
    names = [c.name for c in b.forces.grasp.contacts]
    assert names == [f"{s}_{f}" for s in ("left", "right") for f in ("index", "middle", "thumb")]
    G = b.forces.grasp.grasp_map()
    assert G.shape == (6, 4 * 6)
    assert np.linalg.matrix_rank(G[:, :12]) == np.linalg.matrix_rank(G[:, 12:]) == 6
    forces = np.array([c.force for c in b.contacts])
    assert np.all(forces[:, 2] > 0.1)  # every contact presses
    assert arm_load(b, "left") > 0.05 and arm_load(b, "right") > 0.05
    # Move the box's centre of mass 8 cm toward the left hand, the contacts unchanged:
    # the left hand lifts more of the weight, the right one less. (Textbook cones, S = 1:
    # in the cones of mu / 2 the min-norm forces carry the moment by squeezing harder
    # within each hand instead, and the shares barely move.)
    placement = g1.place_object(g1.q_grasp)
    shifted = []
    for dy in (0.0, 0.08):
        wMo = pin.SE3(placement.wMo.rotation, placement.wMo.translation + np.array([0.0, dy, 0.0]))
        held = HeldObject(wMo=wMo, contacts=placement.contacts)
        shifted.append(torque_budget(g1, g1.q_grasp, held, object_mass=0.5, safety_factor=1.0))
    assert all(s.status is BudgetStatus.OK for s in shifted)
    (left_0, right_0), (left_1, right_1) = (lifted(s) for s in shifted)
    assert left_0 + right_0 == pytest.approx(0.5 * 9.81, abs=1e-6)
    assert left_1 + right_1 == pytest.approx(0.5 * 9.81, abs=1e-6)
    assert left_1 > left_0 + 0.5 and right_1 < right_0 - 0.5  # [N]
    assert arm_load(shifted[1], "left") > arm_load(shifted[0], "left") + 1.0  # [N m]


def lifted(budget) -> tuple[float, float]:
    """Upward force [N] the left and the right hand's contacts apply on the object."""
    basis = statics.ContactModel.SOFT_FINGER.basis
    up = {"left": 0.0, "right": 0.0}
    for c in budget.contacts:
        up[c.name.split("_")[0]] += (c.wMc.rotation @ (basis @ c.force)[:3])[2]
    return up["left"], up["right"]


def bad(tmp_path, change, name="bad.toml"):
    """A copy of the so101 spec changed by ``change(spec)``, written as TOML, then loaded."""
    spec = spec_of("so101")
    change(spec)
    return robots.from_spec(write(tmp_path / name, spec))


def test_the_toml_writer_round_trips(tmp_path, every):
    assembly = bad(tmp_path, lambda spec: None)
    np.testing.assert_array_equal(assembly.q_grasp, every["so101"].q_grasp)
    np.testing.assert_array_equal(assembly.effort_limits, every["so101"].effort_limits)


def pop(path):
    def change(spec):
        table = spec
        for key in path[:-1]:
            table = table[key]
        del table[path[-1]]

    return change


def put(path, value):
    def change(spec):
        table = spec
        for key in path[:-1]:
            table = table[key]
        table[path[-1]] = value

    return change


def append(path, value):
    def change(spec):
        table = spec
        for key in path:
            table = table[key]
        table.append(value)

    return change


def two_spheres_on_one_origin(spec):
    """Both fingertips spheres at the origin of one frame: one contact, refused."""
    for tip in spec["fingertips"]:
        for key in ("normal", "x_axis", "size", "xyz"):
            tip.pop(key)
        tip.update(kind="sphere", radius=0.01, frame="gripper_link")


def urdf_part(text, name="arm.urdf", dirs=None):
    """A change that replaces the spec's model by a URDF file holding ``text``."""

    def change(spec):
        spec["parts"] = [{"urdf": name} | ({} if dirs is None else {"package_dirs": dirs})]
        spec["_files"] = {name: text}

    return change


#: (change, key of the error, words of its message). Each changes one thing.
BAD_SPECS = [
    (pop(["name"]), "name", "missing"),
    (pop(["parts"]), "parts", "missing"),
    (pop(["fingertips", 0, "normal"]), "fingertips[0].normal", "missing"),
    (pop(["configurations", "q_open"]), "configurations.q_open", "missing"),
    (put(["robot"], "so101"), "robot", "unknown key"),
    (put(["description"], 5), "description", "wrong type"),
    (put(["fingertips"], [1, 2]), "fingertips", "[1, 2]"),
    (put(["parts"], []), "parts", "[]"),
    (put(["fingertips", 0, "normal"], [0.0, 0.0, 0.0]), "fingertips[0].normal", "zero"),
    (put(["fingertips", 0, "normal"], [0.0, "x", 1.0]), "fingertips[0].normal", "'x'"),
    (put(["limits", 0, "value"], -1.0), "limits[0].value", "-1.0"),
    (put(["limits", 0, "value"], 1e300), "limits[0].value", "out of range"),
    (put(["limits", 0, "value"], "big"), "limits[0].value", "wrong type"),
    (put(["limits", 0, "note"], 5), "limits[0].note", "wrong type"),
    (put(["limits", 0, "source"], "guess"), "limits[0].source", "datasheet"),
    (put(["fingertips", 0, "size"], [0.01]), "fingertips[0].size", "[0.01]"),
    (put(["fingertips", 0, "size"], [0.01, -0.02]), "fingertips[0].size", "full extents"),
    (put(["fingertips", 0, "radius"], 0.01), "fingertips[0].radius", "given for a pad"),
    (put(["fingertips", 0, "xyz"], [float("inf"), 0.0, 0.0]), "fingertips[0].xyz", "finite"),
    (put(["fingertips", 0, "xyz"], [float("nan"), 0.0, 0.0]), "fingertips[0].xyz", "finite"),
    (put(["fingertips", 0, "xyz"], [2e6, 0.0, 0.0]), "fingertips[0].xyz", "out of range"),
    (put(["fingertips", 0, "kind"], "cylinder"), "fingertips[0].kind", "cylinder"),
    (put(["fingertips", 1, "name"], "fixed_jaw"), "fingertips[1].name", "twice"),
    (put(["fingertips", 0, "radius_mm"], 3.0), "fingertips[0].radius_mm", "unknown key"),
    (put(["fingertips", 0, "joints"], "gripper"), "fingertips[0].joints", "wrong type"),
    (put(["fingertips", 0, "closing"], {"gripper": 0.0}), "fingertips[0].closing", "non-zero"),
    (put(["fingertips", 0, "closing"], {"gripper": "x"}), "fingertips[0].closing.gripper", "type"),
    (put(["parts", 0, "urdf"], "arm.urdf"), "parts[0].robot", "both"),
    (put(["parts", 0, "xyz"], [1e300, 0.0, 0.0]), "parts[0].xyz", "out of range"),
    (put(["parts", 0, "xyz"], [float("nan"), 0.0, 0.0]), "parts[0].xyz", "not finite"),
    (put(["parts", 0, "xyz"], [0.0, 0.0]), "parts[0].xyz", "[0.0, 0.0]"),
    (put(["parts", 0, "xyz"], "up"), "parts[0].xyz", "wrong type"),
    (put(["parts", 0, "rpy"], [0.0, 0.0, 90.0]), "parts[0].rpy", "out of range"),
    (put(["parts", 0, "parent_frame"], "base"), "parts[0].parent_frame", "first part"),
    (put(["parts", 0, "prefix"], 3), "parts[0].prefix", "wrong type"),
    (put(["parts", 0, "name"], ["arm"]), "parts[0].name", "wrong type"),
    (put(["parts", 0, "package_dirs"], ["."]), "parts[0].package_dirs", "only with 'urdf'"),
    (urdf_part(SMALL_URDF, dirs=["no_such_dir"]), "parts[0].package_dirs", "not a folder"),
    (put(["locked", "at"], {"root_joint": "x"}), "locked.at.root_joint", "wrong type"),
    (put(["locked", "way"], 1), "locked.way", "unknown key"),
    (put(["limits", 0, "joints"], ["gripper", "gripper"]), "limits[0].joints", "twice"),
    (put(["configurations", "q_grasp", "gripper"], "x"), "configurations.q_grasp.gripper", "type"),
    (
        put(["configurations", "q_grasp", "gripper"], float("inf")),
        "configurations.q_grasp.gripper",
        "finite",
    ),
    # caught once the model is loaded
    (
        put(["configurations", "q_grasp", "gripper"], 9.0),
        "configurations.q_grasp.gripper",
        "'gripper' = 9 is outside its range [",
    ),
    (
        put(["locked"], {"joints": ["root_joint", "gripper"], "at": {"gripper": 9.0}}),
        "locked.at.gripper",
        "'gripper' = 9 is outside its range [",
    ),
    (put(["fingertips", 0, "closing"], {"elbow_flex": 1.0}), "fingertips[0].closing", "elbow"),
    (two_spheres_on_one_origin, "fingertips[1].frame", "already the contact frame"),
    (append(["parts"], {"robot": "so101"}), "parts[1].prefix", "clash"),
    (urdf_part("garbage <<<"), "parts[0].urdf", "not well-formed"),
    (urdf_part(""), "parts[0].urdf", "not well-formed"),
    (urdf_part('<robot name="x"></robot>'), "parts[0].urdf", "no <link>"),
    (
        urdf_part(SMALL_URDF.replace('<child link="tip"/>', '<child link="top"/>')),
        "parts[0].urdf",
        "joint 'hinge': its child link 'top' is not a <link>",
    ),
    (urdf_part('name = "x"\n[[parts]]\nrobot = "ur5"\n'), "parts[0].urdf", "not well-formed"),
    (
        urdf_part(SMALL_URDF.replace('<sphere radius="0.01"/>', '<mesh filename="tip.stl"/>')),
        "parts[0].urdf",
        "mesh 'tip.stl' not found",
    ),
    (
        urdf_part(SMALL_URDF.replace('<sphere radius="0.01"/>', '<mesh filename="bad.stl"/>')),
        "parts[0].urdf",
        "cannot be read",
    ),
]


def bad_files(tmp_path, spec):
    """Write the files a change asks for (``spec["_files"]``) next to the spec."""
    for name, text in spec.pop("_files", {}).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "bad.stl").write_text("not a mesh")


@pytest.mark.parametrize(("change", "key", "words"), BAD_SPECS)
def test_bad_specs_name_the_file_and_the_key(tmp_path, change, key, words):
    spec = spec_of("so101")
    change(spec)
    bad_files(tmp_path, spec)
    path = write(tmp_path / "bad.toml", spec)
    with pytest.raises(StaticsError) as caught:
        robots.from_spec(path)
    error = caught.value
    message = str(error)
    if isinstance(error, UnknownNameError):
        assert key in error.kind and "bad.toml" in error.kind and words in message
        return
    assert isinstance(error, SpecError), message
    assert error.key == key
    assert error.source.endswith("bad.toml")
    assert "bad.toml" in message and repr(key) in message and words in message
    assert "allowed" in message and "\n" not in message


def test_a_urdf_failure_names_the_urdf_and_its_line(tmp_path):
    spec = spec_of("so101")
    mesh_line = SMALL_URDF.replace('<sphere radius="0.01"/>', '<mesh filename="tip.stl"/>')
    urdf_part(mesh_line)(spec)
    bad_files(tmp_path, spec)
    with pytest.raises(SpecError) as caught:
        robots.from_spec(write(tmp_path / "bad.toml", spec))
    line = next(i for i, text in enumerate(mesh_line.splitlines(), 1) if "tip.stl" in text)
    assert f"{tmp_path / 'arm.urdf'}, row {line}: mesh 'tip.stl' not found" in str(caught.value)


def test_out_of_range_values_name_the_joint_value_and_range(tmp_path, every):
    model = every["so101"].model
    joint = model.joints[model.getJointId("gripper")]
    low, high = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
    with pytest.raises(SpecError) as caught:
        bad(tmp_path, put(["configurations", "q_grasp", "gripper"], 9.0))
    assert f"joint 'gripper' = 9 is outside its range [{low:.6g}, {high:.6g}] rad" in str(
        caught.value
    )
    (tmp_path / "small.urdf").write_text(SMALL_URDF)
    spec = {
        "name": "small",
        "parts": [{"urdf": str(tmp_path / "small.urdf")}],
        "configurations": {"q_grasp": {}, "q_open": {"hinge": 0.7}},
    }
    with pytest.raises(SpecError, match=r"'hinge' = 0 \(not set: its neutral value\) is outside"):
        robots.from_spec(spec)
    spec["configurations"]["q_grasp"] = {"hinge": 0.6}
    assert robots.from_spec(spec).q_grasp.tolist() == [0.6]


def test_an_added_frame_must_have_a_new_name(tmp_path):
    (tmp_path / "small.urdf").write_text(SMALL_URDF.replace('"tip"', '"tip_pad"'))
    spec = {
        "name": "small",
        "parts": [{"urdf": str(tmp_path / "small.urdf")}],
        "fingertips": [
            {"name": "tip", "frame": "tip_pad", "kind": "pad", "normal": [1.0, 0.0, 0.0]}
            | {"size": [0.01, 0.01]}
        ],
        "configurations": {"q_grasp": {"hinge": 0.6}, "q_open": {"hinge": 0.6}},
    }
    with pytest.raises(SpecError, match="'tip_pad' is already a frame of the model") as caught:
        robots.from_spec(spec)
    assert caught.value.key == "fingertips[0].name"
    spec["fingertips"][0]["name"] = "pad"
    assert robots.from_spec(spec).fingertips[0].frame == "pad_pad"


def test_a_joint_in_two_limit_groups_is_refused(tmp_path):
    def change(spec):
        spec["limits"].append({"joints": ["grip*"], "value": 1.0, "source": "user"})

    with pytest.raises(SpecError, match="twice") as caught:
        bad(tmp_path, change)
    assert caught.value.key == "limits[1].joints"


def test_a_zero_urdf_effort_needs_a_limit_group(tmp_path):
    (tmp_path / "small.urdf").write_text(SMALL_URDF.replace('effort="3"', 'effort="0"'))
    spec = {
        "name": "small",
        "parts": [{"urdf": str(tmp_path / "small.urdf")}],
        "configurations": {"q_grasp": {"hinge": 0.6}, "q_open": {"hinge": 0.6}},
    }
    with pytest.raises(SpecError, match="'hinge' have no usable effort limit"):
        robots.from_spec(spec)
    spec["limits"] = [{"joints": ["hinge"], "value": 2.0, "source": "user"}]
    assert robots.from_spec(spec).effort_limits.tolist() == [2.0]


def test_spec_files_that_cannot_be_read(tmp_path):
    """Missing, a directory, a FIFO (never opened: it would block), too large, Latin-1."""
    with pytest.raises(SpecError, match="no such file"):
        robots.from_spec(tmp_path / "nowhere.toml")
    with pytest.raises(SpecError, match="no such file"):
        robots.load(tmp_path / "nowhere.toml")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(SpecError, match="not a regular file"):
        robots.from_spec(tmp_path / "folder.toml")
    os.mkfifo(tmp_path / "fifo.toml")
    with pytest.raises(SpecError, match="not a regular file"):
        robots.from_spec(tmp_path / "fifo.toml")
    large = tmp_path / "large.toml"
    large.write_text(to_toml(spec_of("so101")) + "#" * MAX_SPEC_BYTES)
    with pytest.raises(SpecError, match="too large") as caught:
        robots.from_spec(large)
    assert str(MAX_SPEC_BYTES) in str(caught.value)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(to_toml(spec_of("so101")).replace("so101", "s\xf6101").encode("latin-1"))
    with pytest.raises(SpecError, match="not UTF-8 text \\(byte 0xf6 at offset"):
        robots.from_spec(latin)
    broken = tmp_path / "broken.toml"
    broken.write_text("name = \n")
    with pytest.raises(SpecError, match="not valid TOML"):
        robots.from_spec(broken)


@pytest.mark.parametrize("value", [None, 123, b'name = "x"', 1.5, ["so101.toml"], ""])
def test_from_spec_takes_a_path_or_a_mapping(value):
    with pytest.raises(InvalidValueError, match="spec="):
        robots.from_spec(value)


def test_from_spec_name_and_load_arguments_are_checked():
    with pytest.raises(InvalidValueError, match="name=5"):
        robots.from_spec(SPECS_DIR / "so101.toml", name=5)
    for value in (None, 5, ""):
        with pytest.raises(InvalidValueError, match="robot name"):
            robots.load(value)
    with pytest.raises(InvalidValueError, match="statics robot init ur3_gripper"):
        robots.load("ur3_gripper")
    with pytest.raises(UnknownNameError, match="pand"):
        robots.load("pand")


def test_register_checks_its_arguments_before_any_work(monkeypatch, tmp_path):
    monkeypatch.setattr(robots, "_registry", dict(robots._registry))  # restored after the test
    with pytest.raises(InvalidValueError, match="name=5"):
        robots.register(5, EXAMPLE)
    with pytest.raises(InvalidValueError, match="name=''"):
        robots.register("", EXAMPLE)
    with pytest.raises(InvalidValueError, match="spec_or_builder=42"):
        robots.register("x", 42)
    with pytest.raises(SpecError, match=r"'parts\[0\]\.xyz'"):  # read and checked now
        spec = spec_of("so101")
        spec["parts"][0]["xyz"] = [1e300, 0.0, 0.0]
        robots.register("x", spec)
    assert "x" not in robots.available()
    robots.register("y", lambda: "not an assembly")
    with pytest.raises(InvalidValueError, match="an Assembly"):
        robots.load("y")


@pytest.mark.parametrize(
    ("change", "kind", "close"),
    [
        (put(["fingertips", 0, "frame"], "gripper_lnk"), "frame", "gripper_link"),
        (put(["fingertips", 0, "joints"], ["griper"]), "joint", "gripper"),
        (put(["limits", 0, "joints"], ["elbow_flexx"]), "joint", "elbow_flex"),
        (put(["configurations", "q_grasp", "wrist_rol"], 0.0), "joint", "wrist_roll"),
        (put(["parts", 0, "robot"], "so_101"), "example-robot-data robot", "so101"),
        (put(["locked", "joints"], ["roots_joint"]), "joint", "root_joint"),
        (put(["placement"], {"fingertips": ["fixed_jaws"]}), "fingertip", "fixed_jaw"),
        (
            append(["parts"], {"robot": "so101", "prefix": "b_", "parent_frame": "gripper_lnk"}),
            "frame",
            "gripper_link",
        ),
    ],
)
def test_unknown_names_list_close_matches(tmp_path, change, kind, close):
    with pytest.raises(UnknownNameError) as caught:
        bad(tmp_path, change)
    assert caught.value.kind.startswith(kind)
    assert "bad.toml" in caught.value.kind
    assert close in caught.value.close_matches


def cli_error(capsys, argv):
    """Exit status and stderr of the command line (which must print no traceback)."""
    status = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err


def test_bad_specs_on_the_command_line_exit_2_with_one_line(tmp_path, capsys):
    cases = {"garbage.urdf": "garbage <<<", "empty.urdf": "", "spec.urdf": 'name = "x"\n'}
    cases["unlinked.urdf"] = SMALL_URDF.replace('<child link="tip"/>', '<child link="top"/>')
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
    spec = spec_of("so101")
    spec["parts"].append({"robot": "so101"})
    twice = write(tmp_path / "twice.toml", spec)
    spec = spec_of("so101")
    spec["parts"][0]["xyz"] = [1e300, 0.0, 0.0]
    far = write(tmp_path / "far.toml", spec)
    latin = tmp_path / "latin.toml"
    latin.write_bytes('name = "s\xf6101"\n'.encode("latin-1"))
    (tmp_path / "dir.toml").mkdir()
    runs = [
        ["robot", "describe", str(tmp_path / "garbage.urdf")],
        ["robot", "describe", str(tmp_path / "empty.urdf")],
        ["robot", "describe", str(tmp_path / "unlinked.urdf")],
        ["robot", "init", str(tmp_path / "spec.urdf")],
        ["budget", "--robot", str(twice)],
        ["budget", "--robot", str(far)],
        ["robot", "describe", str(latin)],
        ["robot", "describe", str(tmp_path / "dir.toml")],
        ["robot", "describe", "no_such_robot"],
    ]
    for argv in runs:
        status, err = cli_error(capsys, argv)
        assert status == 2, (argv, err)
        assert err.count("\n") == 1 and err.startswith("statics "), err


def test_cli_describes_a_spec_and_budgets_it(capsys):
    assert main(["robot", "describe", str(SPECS_DIR / "so101.toml")]) == 0
    out = capsys.readouterr().out
    assert "fixed_jaw_pad" in out and "STS3215" in out and "fixed_jaw" in out
    assert main(["budget", "--robot", str(EXAMPLE)]) == 0
    out = capsys.readouterr().out
    assert "kinova_allegro" in out and URDF_FALLBACK in out and "Status: OK" in out
    assert main(["robot", "describe", "pand"]) == 2
    assert "unknown robot" in capsys.readouterr().err
