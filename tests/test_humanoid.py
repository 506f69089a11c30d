"""The MuJoCo humanoid: the paper's preset, the general rule, the written XML."""
import glob
import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from core.errors import MocapFormatError, NotAHumanoidError
from core.humanoid import build
from core.mocap import find_asf, load
from conftest import MOCAP, ROOT, mocap

PAPER_HINGES = {"lfemur": 3, "rfemur": 3, "ltibia": 1, "rtibia": 1, "lfoot": 3, "rfoot": 3, "upperback": 3,
                "lowerneck": 3, "lclavicle": 2, "rclavicle": 2, "lhumerus": 3, "rhumerus": 3, "lradius": 1, "rradius": 1}


@pytest.fixture(scope="module")
def ballet():
    return load(mocap("cmu/amc/05_06.amc"), asf=mocap("cmu/asf/08.asf"))


def test_cmu_preset_is_the_papers_38_dof_humanoid(ballet):
    hum = build(ballet)
    m = hum.model
    assert hum.preset == "cmu"
    assert (m.nq, m.nv, m.nu) == (39, 38, 32)
    assert 18 <= m.nbody - 1 <= 22
    hinges = {p.name: len(p.hinge_names) for p in hum.plan if p.hinge_names}
    assert hinges == PAPER_HINGES
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == pytest.approx(1 / 450)
    assert hum.mass_kg == pytest.approx(65.0)


def test_gains_follow_the_papers_table(ballet):
    m = build(ballet).model
    for name, kp in (("lfemur_rx", 500), ("ltibia_rx", 500), ("lfoot_h0", 400), ("upperback_rx", 1000),
                     ("lowerneck_rx", 200), ("lhumerus_rx", 400), ("lclavicle_ry", 400), ("lradius_rx", 300)):
        act = m.actuator(name)
        assert act.gainprm[0] == pytest.approx(kp), name
        assert -act.biasprm[2] == pytest.approx(kp / 10), name  # kv
        assert 50 <= act.forcerange[1] <= 200


def test_torque_scale_multiplies_the_limits_and_leaves_the_gains(ballet):
    base, strong = build(ballet).model, build(ballet, torque_scale=1.5).model
    np.testing.assert_allclose(strong.actuator_forcerange, 1.5 * base.actuator_forcerange)
    np.testing.assert_array_equal(strong.actuator_gainprm, base.actuator_gainprm)
    assert strong.actuator("lfoot_h0").forcerange[1] == pytest.approx(150.0)  # the ankle: 100 N m x 1.5


def test_mass_option_and_floor_contacts_only(ballet):
    hum = build(ballet, total_mass_kg=80.0)
    assert hum.mass_kg == pytest.approx(80.0)
    m = hum.model
    body_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
    floor = m.geom("floor").id
    for g in body_geoms:  # a body geom collides with the floor but not with other body geoms
        assert (m.geom_contype[g] & m.geom_conaffinity[floor]) or (m.geom_contype[floor] & m.geom_conaffinity[g])
        assert not (m.geom_contype[g] & m.geom_conaffinity[body_geoms[0]])
    feet = [m.geom_type[g] for g in body_geoms if m.body(m.geom_bodyid[g]).name in ("lfoot", "rfoot")]
    assert feet and all(t == mujoco.mjtGeom.mjGEOM_BOX for t in feet)


def test_cli_writes_xml_that_plain_mujoco_loads(tmp_path):
    out = tmp_path / "h.xml"
    proc = subprocess.run([sys.executable, "-m", "core", "humanoid", "--asf", str(mocap("cmu/asf/08.asf")),
                           "--out", str(out), "--json"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    for key in ("nq", "nv", "nu", "nbody", "mass_kg", "height_m"):
        assert key in info
    assert (info["nq"], info["nv"]) == (39, 38)
    m = mujoco.MjModel.from_xml_path(str(out))
    assert (m.nq, m.nu) == (39, 32)


def test_cli_refuses_a_hand_with_a_clear_message():
    proc = subprocess.run([sys.executable, "-m", "core", "humanoid", str(mocap("robust/jaanga/hand1.bvh"))],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "hand1.bvh" in proc.stderr and "humanoid" in proc.stderr
    assert "Traceback" not in proc.stderr


def _all_clips():
    if not MOCAP.is_dir():
        return []
    files = sorted(glob.glob(str(MOCAP / "**" / "*.bvh"), recursive=True) + glob.glob(str(MOCAP / "**" / "*.amc"), recursive=True))
    files = [f for f in files if "/malformed/" not in f]
    # The 131 Bandai locomotion clips share one skeleton: a few of them stand for all.
    return [f for f in files if "dataset-2_normal" not in f or f.endswith("_001.bvh")]


ASF_FOR = {"02_01.amc": "12.asf", "backflip.amc": "backflip.asf", "charleston1.amc": "charleston.asf",
           "charleston2.amc": "charleston.asf", "zeros.amc": "01.asf"}


@pytest.mark.parametrize("path", _all_clips(), ids=lambda p: p.split("mocap/")[-1])
def test_every_shared_clip_builds_or_is_refused_clearly(path):
    name = path.split("/")[-1]
    asf = str(MOCAP / "cmu" / "asf" / ASF_FOR[name]) if name in ASF_FOR else None
    if path.endswith(".amc") and asf is None and find_asf(path) is None:
        asf = str(MOCAP / "cmu" / "asf" / "08.asf")  # the paper plays every clip on subject 08
    clip = load(path, asf=asf)
    try:
        hum = build(clip)
    except NotAHumanoidError as e:
        assert name in str(e)
        assert len(clip.skeleton.joints) < 40 or "hand" in str(e).lower() or "leg" in str(e) or "arm" in str(e)
        return
    m = hum.model
    assert m.nq == 7 + m.njnt - 1 and m.nu == m.njnt - 1
    assert 10 <= m.nbody - 1 <= 40
    assert 0.8 < hum.height_m < 2.3


def test_non_humanoids_are_refused():
    for rel in ("robust/jaanga/hand1.bvh", "robust/jaanga/hello-world.bvh", "robust/fairmotion/sinusoidal.bvh",
                "robust/bvh_anim/test_simple.bvh"):
        with pytest.raises(NotAHumanoidError) as err:
            build(load(mocap(rel)))
        assert isinstance(err.value, MocapFormatError)
        assert rel.split("/")[-1] in str(err.value)


def test_a_bvh_channel_near_pi_gets_a_limit_like_its_mirror():
    """Bandai's UpperLeg_L_Zrotation runs 2.9 to 3.5 rad in the file; the hinge angles centre
    it on -3.1. Its range came from the raw channel (on the other turn, cut at pi) widened to
    hold the hinge angles: the whole circle, no limit, while the right hip had one."""
    clip = load(mocap("bandai/dataset-2_normal/dataset-2_run_normal_001.bvh"))
    raw = clip.motion.angles[:, clip.skeleton.dof_slices[clip.skeleton.index["UpperLeg_L"]]][:, 0]
    assert raw.min() < np.pi < raw.max(), "the file's channel crosses pi"
    m = build(clip).model
    left, right = m.joint("UpperLeg_L_Zrotation").range, m.joint("UpperLeg_R_Zrotation").range
    assert np.ptp(left) < 1.5 and np.ptp(right) < 1.5
    assert np.allclose(left, right, atol=0.1)
    widths = m.jnt_range[1:, 1] - m.jnt_range[1:, 0]
    assert widths.max() < np.pi, "no hinge of a walking clip is left without a limit"


def _foot_contact_params(hum):
    """(solref, friction) of the contacts of the humanoid dropped 5 cm into the floor."""
    m = hum.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    lowest = min(float(d.geom_xpos[g, 2]) for g in range(1, m.ngeom))
    d.qpos[2] -= lowest + 0.05  # every low geom now reaches below the floor
    mujoco.mj_forward(m, d)
    assert d.ncon > 0
    return d.contact[0].solref.copy(), d.contact[0].friction[0]


def test_the_floor_decides_its_contacts_when_asked_and_mujoco_mixes_them_otherwise(ballet):
    mixed = build(ballet, floor_timeconst_s=0.01, floor_friction=0.6)
    solref, friction = _foot_contact_params(mixed)
    assert solref[0] == pytest.approx(0.015) and friction == pytest.approx(1.0)  # the mean, the larger
    floor = build(ballet, floor_timeconst_s=0.01, floor_friction=0.6, floor_decides_contact=True)
    solref, friction = _foot_contact_params(floor)
    assert solref[0] == pytest.approx(0.01) and friction == pytest.approx(0.6)


def _held_on_floor(model, steps=135):
    """(qpos (nq,), most solver iterations of a step) after `steps` steps from the zero pose
    with its PD targets held (0.3 s at the default 450 Hz); the feet must end on the floor."""
    data = mujoco.MjData(model)
    most = 0
    for _ in range(steps):
        mujoco.mj_step(model, data)
        most = max(most, int(data.solver_niter[0]))
    assert data.ncon > 0, "the feet should be on the floor"
    return data.qpos.copy(), most


def test_solver_iterations_cap_the_constraint_solver_and_refuse_zero(ballet):
    from core.config_util import ConfigError, from_dict
    from core.humanoid import HumanoidConfig

    assert build(ballet).model.opt.iterations == 100  # MuJoCo's default, every old job's
    capped = build(ballet, solver="pgs", solver_iterations=20)
    assert capped.model.opt.iterations == 20
    # 0.3 s held in the zero pose, on the floor: the cap binds (PGS wants more at its
    # tolerance), and the motion is the same to 2 mm and 2 mrad
    (free, free_most), (held, held_most) = (_held_on_floor(build(ballet, solver="pgs").model),
                                            _held_on_floor(capped.model))
    assert free_most > 20 and held_most <= 20
    np.testing.assert_allclose(held, free, atol=2e-3)
    with pytest.raises(ConfigError, match=r"humanoid.solver_iterations: 0 is out of range; allowed: an integer >= 1"):
        from_dict(HumanoidConfig, {"solver_iterations": 0}, "humanoid")


def test_the_solver_option_picks_mujocos_constraint_solver_and_refuses_an_unknown_one(ballet):
    from core.config_util import ConfigError, from_dict
    from core.humanoid import HumanoidConfig

    assert build(ballet).model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON  # MuJoCo's default, every old job's
    pgs = build(ballet, solver="pgs")
    assert pgs.model.opt.solver == mujoco.mjtSolver.mjSOL_PGS
    assert build(ballet, solver="cg").model.opt.solver == mujoco.mjtSolver.mjSOL_CG
    # the same physics to within the solvers' tolerance: 0.3 s held in the zero pose, on the floor
    np.testing.assert_allclose(_held_on_floor(pgs.model)[0], _held_on_floor(build(ballet).model)[0], atol=1e-3)
    with pytest.raises(ConfigError, match=r"humanoid.solver: unknown solver 'sor'; choose one of newton, pgs, cg"):
        from_dict(HumanoidConfig, {"solver": "sor"}, "humanoid")  # a job config's "humanoid" section
