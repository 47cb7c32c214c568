"""The CasADi symbolic model agrees with pinocchio (FK, velocities, CoM, momentum,
RNEA, Jacobians, integrate / difference)."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from locoman.common.errors import ModelError
from locoman.common.robot import SymbolicModel, load_robot

N_CONFIGS = 50
TOL = 1e-9


def random_q(model, rng):
    """Random joints within limits, random position, random unit base quaternion."""
    q = np.empty(model.nq)
    q[0:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    q[7:] = rng.uniform(lo, hi)
    return q


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def sym(robot):
    return SymbolicModel(robot.model)


@pytest.fixture(scope="module")
def samples(robot):
    rng = np.random.default_rng(20240601)
    m = robot.model
    return [
        (random_q(m, rng), rng.normal(size=m.nv), rng.normal(size=m.nv)) for _ in range(N_CONFIGS)
    ]


def test_frame_placements_match(robot, sym, samples):
    """Every frame's world placement equals pinocchio's framesForwardKinematics."""
    m, d = robot.model, robot.model.createData()
    names = [f.name for f in m.frames]
    fns = [sym.frame_placement(n) for n in names]
    fk_all = ca.Function("all", [sym.q], [ca.vertcat(*[ca.vec(e) for f in fns for e in f(sym.q)])])
    worst = 0.0
    for q, _, _ in samples:
        pin.framesForwardKinematics(m, d, q)
        ref = np.concatenate(
            [
                np.concatenate([d.oMf[i].translation, d.oMf[i].rotation.ravel("F")])
                for i in range(len(names))
            ]
        )
        worst = max(worst, np.max(np.abs(np.array(fk_all(q)).ravel() - ref)))
    assert worst <= TOL


def test_frame_velocities_match(robot, sym, samples):
    """Contact and link frame velocities (LOCAL_WORLD_ALIGNED) equal pinocchio's."""
    m, d = robot.model, robot.model.createData()
    names = list(robot.contact_frames) + ["pelvis", "torso_link", "head_link"]
    for q, v, _ in samples:
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacements(m, d)
        for n in names:
            ref = pin.getFrameVelocity(m, d, m.getFrameId(n), pin.LOCAL_WORLD_ALIGNED).vector
            got = np.array(sym.frame_velocity(n)(q, v)).ravel()
            assert np.max(np.abs(got - ref)) <= TOL


def test_com_and_centroidal_momentum_match(robot, sym, samples):
    """CoM and centroidal momentum h = A_G v equal pinocchio's."""
    m, d = robot.model, robot.model.createData()
    com, hg = sym.com(), sym.centroidal_momentum()
    for q, v, _ in samples:
        assert np.max(np.abs(np.array(com(q)).ravel() - pin.centerOfMass(m, d, q))) <= TOL
        ref = pin.computeCentroidalMomentum(m, d, q, v).vector
        assert np.max(np.abs(np.array(hg(q, v)).ravel() - ref)) <= TOL


def test_rnea_matches(robot, sym, samples):
    """Inverse dynamics equals pinocchio's rnea (incl. gravity and base rows)."""
    m, d = robot.model, robot.model.createData()
    rnea = sym.rnea()
    for q, v, a in samples:
        ref = pin.rnea(m, d, q, v, a)
        assert np.max(np.abs(np.array(rnea(q, v, a)).ravel() - ref)) <= 1e-8 * max(
            1.0, np.max(np.abs(ref))
        )


def test_frame_jacobian_matches(robot, sym, samples):
    """d(frame velocity)/dv equals pin.computeFrameJacobian (LOCAL_WORLD_ALIGNED)."""
    m, d = robot.model, robot.model.createData()
    for n in robot.contact_frames:
        nu = sym.frame_velocity(n)(sym.q, sym.v)
        J = ca.Function("J", [sym.q], [ca.jacobian(nu, sym.v)])
        for q, _, _ in samples[:10]:
            ref = pin.computeFrameJacobian(m, d, q, m.getFrameId(n), pin.LOCAL_WORLD_ALIGNED)
            assert np.max(np.abs(np.array(J(q)) - ref)) <= TOL


def test_position_jacobian_via_integrate_matches(robot, sym, samples):
    """d p_frame(q ⊕ dv)/d dv at 0 equals the linear rows of the frame Jacobian."""
    m, d = robot.model, robot.model.createData()
    dv = ca.SX.sym("dv", m.nv)
    p, _ = sym.frame_placement("left_palm")(sym.integrate()(sym.q, dv))
    J = ca.Function("J", [sym.q, dv], [ca.jacobian(p, dv)])
    for q, _, _ in samples[:10]:
        ref = pin.computeFrameJacobian(m, d, q, m.getFrameId("left_palm"), pin.LOCAL_WORLD_ALIGNED)
        assert np.max(np.abs(np.array(J(q, np.zeros(m.nv))) - ref[:3])) <= TOL


def test_integrate_difference_match(robot, sym, samples):
    """integrate and difference equal pin.integrate / pin.difference."""
    m = robot.model
    integ, diff = sym.integrate(), sym.difference()
    for q, v, _ in samples:
        ref = pin.integrate(m, q, v)
        got = np.array(integ(q, v)).ravel()
        sign = np.sign(np.dot(got[3:7], ref[3:7]))  # q and -q are the same rotation
        got[3:7] *= sign
        assert np.max(np.abs(got - ref)) <= TOL
        q1 = pin.integrate(m, q, 0.5 * v)
        assert np.max(np.abs(np.array(diff(q, q1)).ravel() - pin.difference(m, q, q1))) <= TOL


def test_exp_log_hessians_finite_at_zero(sym, robot):
    """Exact Hessians of integrate/difference stay finite at zero rotation."""
    q = robot.q_standing
    dv = ca.SX.sym("dv", sym.nv)
    out = sym.integrate()(sym.q, dv)
    H = ca.Function("H", [sym.q, dv], [ca.hessian(ca.sumsqr(out), dv)[0]])
    assert np.all(np.isfinite(np.array(H(q, np.zeros(sym.nv)))))
    q1 = ca.SX.sym("q1", sym.nq)
    e = ca.sumsqr(sym.difference()(sym.q, q1))
    H2 = ca.Function("H2", [sym.q, q1], [ca.hessian(e, q1)[0]])
    assert np.all(np.isfinite(np.array(H2(q, q))))


def test_mx_inputs_work(sym, robot):
    """Functions built on SX accept MX arguments and give the same values."""
    qm = ca.MX.sym("q", sym.nq)
    p, _ = sym.frame_placement("right_sole")(qm)
    f = ca.Function("f", [qm], [p])
    ref = np.array(sym.frame_placement("right_sole")(robot.q_standing)[0]).ravel()
    assert np.allclose(np.array(f(robot.q_standing)).ravel(), ref, atol=1e-15)


def test_unknown_frame_raises(sym):
    """An unknown frame name is a ModelError."""
    with pytest.raises(ModelError, match="unknown frame"):
        sym.frame_placement("no_such_frame")


def test_unsupported_joint_raises():
    """A model with an unsupported joint type is a ModelError naming it."""
    m = pin.Model()
    m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slider")
    with pytest.raises(ModelError, match="JointModelPX"):
        SymbolicModel(m)


def test_reduced_model_matches(samples):
    """A locked-joint model reduces nq and its symbolic FK still matches pinocchio."""
    robot = load_robot(["left_wrist_yaw_joint", "right_wrist_yaw_joint"])
    m, d = robot.model, robot.model.createData()
    assert m.nq == 34 and m.nv == 33
    sym = SymbolicModel(m)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = random_q(m, rng)
        pin.framesForwardKinematics(m, d, q)
        p, R = sym.frame_placement("left_palm")(q)
        M = d.oMf[m.getFrameId("left_palm")]
        assert np.max(np.abs(np.array(p).ravel() - M.translation)) <= TOL
        assert np.max(np.abs(np.array(R) - M.rotation)) <= TOL
