"""Real arms and curved work pieces: the surfaces' frames and coordinates (system level),
the arm loader's preparation and refusals, the command's surface frame, and a user's
mistakes as one line and exit 2."""

import math

import numpy as np
import pytest

from drake_systems.arm import ArmError, describe_arm
from drake_systems.plan import make_plan
from drake_systems.signals import Command, index, span
from drake_systems.surfaces import SurfaceError, SurfaceSpec, make_surface

CENTRE = np.array([0.4, -0.05, 0.12])


def _dome(path, radius=0.25):
    """A convex .obj work piece: a sphere of `radius` (an icosphere, 2562 vertices)."""
    import trimesh

    trimesh.creation.icosphere(subdivisions=4, radius=radius).export(path)
    return path


def test_plate_and_tilted_plate_frames():
    plate = make_surface("plate", CENTRE)
    uv = np.array([[0.01, -0.02], [0.0, 0.0]])
    np.testing.assert_allclose(plate.point(uv, 0.003), np.c_[uv, [0.003, 0.003]] + CENTRE)
    np.testing.assert_allclose(plate.frames(uv), np.broadcast_to(np.eye(3), (2, 3, 3)))
    tilted = make_surface("tilted:30", CENTRE)
    n = tilted.frames(uv)[:, :, 2]
    np.testing.assert_allclose(n, np.tile([0, -0.5, math.sqrt(3) / 2], (2, 1)), atol=1e-12)
    # (0, v) moves up the slope: along the plate's rotated y
    p = tilted.point(np.array([[0.0, 0.02]]))[0] - CENTRE
    np.testing.assert_allclose(p, 0.02 * np.array([0, math.sqrt(3) / 2, 0.5]), atol=1e-12)


def test_cylinder_wraps_the_letter_around_its_axis():
    r = 0.1
    cyl = make_surface("cylinder:0.1", CENTRE)
    theta = 0.3
    uv = np.array([[0.02, r * theta]])  # v is the arc length around the axis
    p = cyl.point(uv, 0.0)[0] - CENTRE
    np.testing.assert_allclose(p, [0.02, r * math.sin(theta), r * math.cos(theta) - r], atol=1e-12)
    R = cyl.frames(uv)[0]
    np.testing.assert_allclose(R[:, 2], [0, math.sin(theta), math.cos(theta)], atol=1e-12)
    np.testing.assert_allclose(R[:, 0], [1, 0, 0], atol=1e-12)  # u along the axis
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # a point above the surface maps back to its (u, v, h): the unrolled coordinates
    h = 0.004
    back = cyl.coordinates(cyl.point(uv, h))[0]
    np.testing.assert_allclose(back, [0.02, r * theta, h], atol=1e-12)
    # the letter stays within 60 degrees of the top
    assert cyl.half_extent_uv[1] == pytest.approx(0.1)
    assert make_surface("cylinder:0.05").half_extent_uv[1] == pytest.approx(0.05 * math.pi / 3)


def test_a_mesh_is_written_on_along_its_tangent_plane(tmp_path):
    dome = make_surface(f"mesh:{_dome(tmp_path / 'dome.obj')}", CENTRE)
    # the centre is the mesh's top, its normal up
    np.testing.assert_allclose(dome.point(np.zeros((1, 2)))[0], CENTRE, atol=1e-9)
    np.testing.assert_allclose(dome.frames(np.zeros((1, 2)))[0][:, 2], [0, 0, 1], atol=1e-3)
    # a point of the letter is the sphere's point straight under it, the normal radial
    uv = np.array([[0.03, -0.02]])
    p = dome.point(uv)[0] - CENTRE + [0, 0, 0.25]
    assert np.linalg.norm(p) == pytest.approx(0.25, abs=2e-4)  # on the (faceted) sphere
    np.testing.assert_allclose(p[:2], uv[0], atol=1e-9)
    n = dome.frames(uv)[0][:, 2]
    assert math.degrees(math.acos(n @ (p / np.linalg.norm(p)))) < 1.0
    back = dome.coordinates(dome.point(uv, 0.002))[0]
    np.testing.assert_allclose(back, [*uv[0], 0.002], atol=1e-9)
    dome.check_convex_under(uv)  # convex: no complaint
    with pytest.raises(SurfaceError, match="leaves the mesh"):
        dome.point(np.array([[0.3, 0.0]]))


def test_a_concave_mesh_under_the_drawing_is_refused(tmp_path):
    import trimesh

    # a slab whose top has a 4 mm dent: its convex hull (Drake's compliant .obj) fills it
    slab = trimesh.creation.box((0.2, 0.2, 0.05)).subdivide().subdivide().subdivide()
    v = slab.vertices.copy()
    dent = (v[:, 2] > 0.024) & (np.abs(v[:, 0] - 0.03) < 0.02) & (np.abs(v[:, 1]) < 0.02)
    v[dent, 2] -= 0.004
    trimesh.Trimesh(v, slab.faces).export(tmp_path / "dented.obj")
    surface = make_surface(f"mesh:{tmp_path / 'dented.obj'}")
    surface.check_convex_under(np.array([[-0.05, 0.0]]))  # the flat part is its own hull
    with pytest.raises(SurfaceError, match="concave under the drawing"):
        surface.check_convex_under(np.array([[0.03, 0.0]]))


@pytest.mark.parametrize(
    "spec, message",
    [
        ("sphere:1", "unknown surface kind 'sphere'"),
        ("cylinder:0", "the radius must be positive"),
        ("cylinder:-0.1", "the radius must be positive"),
        ("cylinder:abc", "is not a number"),
        ("tilted:95", "within"),
        ("mesh:/no/such.obj", "no such file"),
        ("mesh:part.stl", "an .obj file"),
        ("plate:3", "plate takes no value"),
    ],
)
def test_bad_surfaces_are_named(spec, message):
    with pytest.raises(SurfaceError, match=message):
        SurfaceSpec.parse(spec)


def test_the_pybullet_arms_are_prepared():
    xarm = describe_arm("xarm6")
    assert xarm.num_joints == 6 and xarm.root == "link_base" and xarm.flange == "link6"
    panda = describe_arm("panda")
    assert panda.num_joints == 7 and panda.flange == "panda_hand"  # past link8 and the hand
    assert set(panda.held) == {"panda_finger_joint1", "panda_finger_joint2"}
    iiwa = describe_arm("iiwa")
    assert iiwa.num_joints == 7 and iiwa.flange == "lbr_iiwa_link_7" and iiwa.held == ()
    assert "<collision" not in iiwa.xml  # the tool is the one thing that touches


def _urdf(tmp_path, joints: int, mesh: str | None = None) -> str:
    """A chain of `joints` revolute joints, each link a 0.1 m capsule of 1 kg."""
    links, body = [], []
    visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>' if mesh else ""
    for i in range(joints + 1):
        links.append(
            f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" '
            f'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>{visual}</link>'
        )
    for i in range(joints):
        axis = "0 0 1" if i % 2 == 0 else "0 1 0"
        body.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="{axis}"/>'
            f'<limit lower="-3" upper="3" effort="50" velocity="2"/></joint>'
        )
    path = tmp_path / f"chain{joints}.urdf"
    path.write_text(f'<robot name="chain">{"".join(links)}{"".join(body)}</robot>')
    return str(path)


def test_an_arm_is_refused_for_too_few_joints_or_a_missing_flange(tmp_path):
    with pytest.raises(ArmError, match="5 revolute joints .* a 6- or 7-DOF arm is needed"):
        describe_arm(_urdf(tmp_path, 5))
    with pytest.raises(ArmError, match="1 revolute joint from l0 to l1; a 6- or 7-DOF"):
        describe_arm(_urdf(tmp_path, 1))
    with pytest.raises(ArmError, match="--flange tool0: no such link"):
        describe_arm(_urdf(tmp_path, 6), "tool0")
    # a 6-DOF arm with two gripper joints: the error names the flange candidates, and
    # the arm's flange given, the gripper's joints are held
    with pytest.raises(
        ArmError,
        match=r"8 revolute .* --flange \(the link after the 6th revolute joint is l6, after the 7th l7\)",
    ):
        describe_arm(_urdf(tmp_path, 8))
    assert describe_arm(_urdf(tmp_path, 8), "l6").num_joints == 6
    with pytest.raises(ArmError, match="no such file"):
        describe_arm(str(tmp_path / "none.urdf"))
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    with pytest.raises(ArmError, match="cannot read"):
        describe_arm(str(bad))


def test_a_missing_mesh_gives_no_visual_not_a_failed_load(tmp_path):
    from pydrake.multibody.plant import MultibodyPlant

    from drake_systems.station import make_parser

    arm = describe_arm(_urdf(tmp_path, 6, mesh="package://nowhere/link.stl"))
    assert arm.dropped_visuals == 7 and "<visual" not in arm.xml
    plant = MultibodyPlant(0.0)
    (instance,) = make_parser(plant).AddModelsFromString(arm.xml, arm.format)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(arm.root, instance))
    plant.Finalize()
    assert plant.num_actuators() == 6 and plant.num_positions() == 6


def test_the_command_carries_the_surface_frame_and_coordinates():
    """On a cylinder the touch is drawn in (u, v): each command sample is the surface's
    point at its (u, v) and height, with the surface's frame there."""
    from drake_systems.touch_trajectory_source import TouchTrajectorySource
    from hcvae.registry import stroke_order_model, touch_model

    cyl = make_surface("cylinder:0.08", CENTRE)
    dut = TouchTrajectorySource(
        touch=touch_model("pen-short"), num_strokes=2, surface=cyl, contact_z_offset_m=-1e-4
    )
    context = dut.CreateDefaultContext()
    dut.stroke_points_input.FixValue(context, stroke_order_model("T").decode().reshape(-1))
    traj = dut.trajectory(context)
    values = np.array([traj.value(t)[:, 0] for t in np.arange(0, traj.end_time(), 0.01)])
    drawing = values[:, index(Command, "stroke")] >= 0
    uv = values[:, span(Command, "u", "v")]
    p = values[:, span(Command, "x", "z")]
    np.testing.assert_allclose(p[drawing], cyl.point(uv[drawing], -1e-4), atol=1e-12)
    # the frame is the surface's along the path low-passed at FRAME_CUTOFF_HZ (the touch's
    # reciprocation does not swing the wrist): off the exact normal by no more than the
    # angle the touch's own swing along its line turns the cylinder's normal through
    frames = cyl.frames(uv)
    n = values[:, span(Command, "nx", "nz")]
    angle = np.degrees(np.arccos(np.clip(np.einsum("ki,ki->k", n, frames[:, :, 2]), -1, 1)))
    touch = touch_model("pen-short")
    swing = 0.0
    for length in np.linspace(*touch.length_range_m, 5):
        along = touch.decode(np.array([[length, 0.0, 0.0]]))[0, :, 0]
        swing = max(swing, np.abs(along - length * np.linspace(0, 1, len(along))).max())
    assert 0.1 < angle.max() < np.degrees(swing / 0.08) + 0.25
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        np.einsum("ki,ki->k", n, values[:, span(Command, "tx", "tz")]), 0.0, atol=1e-12
    )
    assert np.ptp(uv[drawing, 1]) > 0.01  # the letter spans the arc: the normal turns
    # the commanded velocity is the path's derivative
    v = values[:, span(Command, "vx", "vz")]
    t = np.arange(0, traj.end_time(), 0.01)
    np.testing.assert_allclose(np.gradient(p, t, axis=0)[5:-5], v[5:-5], atol=0.01)


def _cli_error(capsys, *args) -> str:
    from hcvae_app.commands.run_diagram import main

    assert main(["--char", "A", "--no-html", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_bad_arms_and_surfaces_exit_2_with_one_line(capsys, tmp_path):
    out = ["--out", str(tmp_path / "run")]
    assert "no such file" in _cli_error(capsys, "--arm", str(tmp_path / "x.urdf"), *out)
    assert "6- or 7-DOF" in _cli_error(capsys, "--arm", _urdf(tmp_path, 5), *out)
    assert "no such link" in _cli_error(capsys, "--arm", "iiwa", "--flange", "tool0", *out)
    assert "outside the reach" in _cli_error(capsys, "--work-piece", "3,0,0", *out)
    assert "radius must be positive" in _cli_error(capsys, "--surface", "cylinder:0", *out)
    assert "unknown surface kind" in _cli_error(capsys, "--surface", "cone:1", *out)
    assert "base pose needs 6 finite numbers" in _cli_error(capsys, "--base-pose", "1,2", *out)
    assert not (tmp_path / "run").exists()  # refused before anything is written


def test_the_log_gives_u_v_and_the_normal_force_on_a_tilted_plate():
    """A short run on a 20-degree plate: u, v of the tip follow their command, the force
    is along the tilted normal (pressing, near its reference), and the marks lie in the
    surface's coordinates under the letter's first line."""
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    r = simulate(
        make_plan(Scenario(char="A", surface="tilted:20")),
        progress=False,
        record_html=False,
        duration_s=2.5,
    )
    log = r.log
    drawing = log["stroke"] >= 0
    assert drawing.sum() > 500
    np.testing.assert_allclose(log["u"][drawing], log["u_cmd"][drawing], atol=1e-3)
    np.testing.assert_allclose(log["v"][drawing], log["v_cmd"][drawing], atol=1e-3)
    assert abs(np.mean(log["fz"][drawing] - log["fz_cmd"][drawing])) < 0.2
    assert r.summary["cell"]["surface"] == "tilted:20"
    first = np.asarray(r.summary["stroke_points"])[0]
    marked = r.marks[r.marks[:, 3] > 0]
    assert len(marked) > 100
    a, b = first[:2], first[3:5]
    e, m = b - a, marked[:, :2] - a
    d = np.abs(e[0] * m[:, 1] - e[1] * m[:, 0]) / np.linalg.norm(e)
    assert np.median(d) < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize(
    "arm, surface", [("xarm6", "plate"), ("panda", "tilted:20"), ("iiwa", "cylinder:0.1")]
)
def test_each_shipped_arm_writes_a_legible_letter(arm, surface):
    """End to end on each real arm shipped: the run completes, the letter reads back as
    'A', the force and the (u, v) tracking stay near the targets (tolerant bounds)."""
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    s = simulate(
        make_plan(Scenario(char="A", arm=arm, surface=surface)), progress=False, record_html=False
    ).summary
    assert s["completed"] and s["glyphs"][0]["read_as"] == "A"
    assert s["force_rmse_n"] < 0.25 and s["position_rmse_xy_m"] < 1e-3
    assert s["cell"]["arm"] == arm and s["cell"]["surface"] == surface
    assert len(s["controller"]["nominal_inertia"]) == (6 if arm == "xarm6" else 7)


@pytest.mark.slow
def test_a_letter_on_a_mesh_dome(tmp_path):
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    dome = _dome(tmp_path / "dome.obj")
    s = simulate(
        make_plan(Scenario(char="A", surface=f"mesh:{dome}")), progress=False, record_html=False
    ).summary
    assert s["completed"] and s["glyphs"][0]["read_as"] == "A"
    assert s["force_rmse_n"] < 0.25 and s["position_rmse_xy_m"] < 1e-3


def test_an_sdf_arm_loads_as_its_urdf_does():
    """The iiwa's SDF (a <world> file) gives the same chain, actuators and placement."""
    import pybullet_data

    from drake_systems.station import make_cell, make_control_plant

    sdf = describe_arm(f"{pybullet_data.getDataPath()}/kuka_iiwa/model.sdf")
    assert sdf.format == "sdf" and sdf.joints == describe_arm("iiwa").joints
    cell = make_cell(sdf.name)
    plant, _ = make_control_plant("pen", cell)
    assert plant.num_actuators() == 7
    np.testing.assert_allclose(
        cell.surface.X_WS.translation(), make_cell("iiwa").surface.X_WS.translation(), atol=1e-9
    )


@pytest.mark.slow
def test_friction_compensation_brings_the_light_xarm_to_the_force_target():
    """The plate's friction reversals push the xArm 6's tip off its path (docs/DESIGN.md,
    "The controller"): 0.31 mm uv with the paper's law, 0.15 mm with the sensed friction
    compensated, the force within the 0.1 N target either way (0.051 and 0.054 N
    measured, bench_friction)."""
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    runs = {
        on: simulate(
            make_plan(Scenario(char="A", arm="xarm6", friction_compensation=on)),
            progress=False,
            record_html=False,
        ).summary
        for on in (True, False)
    }
    assert runs[True]["force_rmse_n"] <= 0.1 and runs[False]["force_rmse_n"] <= 0.1
    assert runs[True]["position_rmse_xy_m"] <= 0.2e-3 < runs[False]["position_rmse_xy_m"]
    assert runs[True]["scenario"]["friction_compensation"] is True


@pytest.mark.parametrize("arm", ["iiwa", "panda", "arm6"])
def test_a_7dof_arm_s_dob_is_coupled_where_its_diagonal_is_not_enough(arm):
    """The DOB's inner-loop gain I_n M^-1 at the start pose: with the diagonal alone it
    exceeds 5 in a 7-DOF arm's self-motion (and stays under 2 on arm6, Table II's); the
    7-DOF arms' coupled nominal inertia is M itself there, the gain 1."""
    from drake_systems.impedance_dob_controller import nominal_mass_matrix
    from drake_systems.scenario import Scenario

    plan = make_plan(Scenario(char="I", touch="pen-short", arm=arm))
    plant = plan.control_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plan.q_start)
    M = plant.CalcMassMatrix(context)
    diagonal_gain = np.linalg.eigvals(np.diag(np.diag(M)) @ np.linalg.inv(M)).real.max()
    used = nominal_mass_matrix(plan.gains)
    if arm == "arm6":
        assert plan.gains.nominal_mass_matrix is None
        assert np.linalg.eigvals(used @ np.linalg.inv(M)).real.max() < 2.0
    else:
        assert diagonal_gain > 5.0 and plan.gains.nominal_mass_matrix is not None
        np.testing.assert_allclose(used @ np.linalg.inv(M), np.eye(7), atol=1e-9)


@pytest.mark.parametrize("arm", ["arm6", "iiwa", "panda"])
def test_flange_kinematics_is_drakes_forward_kinematics(arm):
    """The compiled chain's flange pose from named joint positions, in any order and
    with names that are not the arm's, is the plant's own (CalcPoseInWorld)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_systems.arm import ArmError
    from drake_systems.station import FlangeKinematics

    kinematics = FlangeKinematics(arm)
    joints = list(kinematics.joints)
    rng = np.random.default_rng(1)
    q = rng.uniform(-1.5, 1.5, (20, len(joints)))
    names = [*joints[::-1], "gripper_finger"]
    got = kinematics(names, np.c_[q[:, ::-1], np.zeros(len(q))])
    plant, flange = kinematics._plant, kinematics._flange
    context = plant.CreateDefaultContext()
    for row, pose in zip(q, got, strict=True):
        for name, angle in zip(joints, row, strict=True):
            plant.GetJointByName(name).set_angle(context, angle)
        X = flange.CalcPoseInWorld(context)
        mine = RigidTransform(
            RotationMatrix(Quaternion(pose[3:] / np.linalg.norm(pose[3:]))), pose[:3]
        )
        assert np.allclose(mine.GetAsMatrix34(), X.GetAsMatrix34(), atol=1e-9)
    with pytest.raises(ArmError, match=f"also needs {joints[-1]}"):
        kinematics(joints[:-1], q[:, :-1])
