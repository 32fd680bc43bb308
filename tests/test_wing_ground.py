"""The wing past the stall, the ground effect and the tilt-inertia reaction (docs/physics.md)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import torch

from tiltbench.vehicles import get_profile, make_vehicle, wing
from tiltbench.vehicles.backend import DUAL, NUMPY, get_ops
from tiltbench.vehicles.dual import seed

STALL = dict(C_D0=0.38, k_CD=0.2, C_D90=1.2, alpha_stall=math.radians(15.0), sharpness=50.0,
             C_L_alpha=5.18)


def _coefficients(ops, alpha):
    return wing.lift_drag_coefficients(ops, alpha, 5.18 * alpha, **STALL)


def test_attached_flow_is_the_linear_polar_and_past_the_stall_a_flat_plate():
    alpha = np.radians(np.array([0.0, 3.0, 8.0]))
    cl, cd = _coefficients(NUMPY, alpha)
    # The sigmoid bends the curve ahead of the stall: 4e-6 at 0°, 0.17 % at 8° (M = 50).
    np.testing.assert_allclose(cl, 5.18 * alpha, rtol=2e-3, atol=1e-12)
    np.testing.assert_allclose(cd, 0.38 + 0.2 * (5.18 * alpha) ** 2, rtol=2e-3)
    cl90, cd90 = _coefficients(NUMPY, np.radians(90.0))
    assert abs(cl90) < 1e-9 and cd90 == pytest.approx(0.38 + 1.2, rel=1e-9)
    # Odd lift, even drag; the lift peaks near the stall angle and falls past it.
    grid = np.radians(np.linspace(-180.0, 180.0, 3601))
    cl, cd = _coefficients(NUMPY, grid)
    np.testing.assert_allclose(cl, -cl[::-1], atol=1e-12)
    np.testing.assert_allclose(cd, cd[::-1], atol=1e-12)
    peak = np.degrees(grid[np.argmax(cl)])
    assert 12.0 < peak < 15.0 and 1.0 < cl.max() < 1.1  # 12.7°, 1.04
    assert np.all(np.abs(cl) <= 1.4) and np.all(cd >= 0.38 - 1e-12) and np.all(cd <= 1.6)


def test_every_backend_gives_the_same_coefficients_and_float32_stays_finite():
    alpha = np.linspace(-math.pi, math.pi, 721)
    ref = np.array(_coefficients(NUMPY, alpha))
    sym = ca.SX.sym("a")
    fn = ca.Function("c", [sym], list(_coefficients(get_ops("casadi"), sym)))
    got = np.array([[float(v) for v in fn(a)] for a in alpha]).T
    np.testing.assert_allclose(got, ref, atol=1e-12)
    t = torch.tensor(alpha, dtype=torch.float32, requires_grad=True)
    cl, cd = _coefficients(get_ops("torch"), t)
    (cl.sum() + cd.sum()).backward()
    assert torch.isfinite(t.grad).all()
    np.testing.assert_allclose(cl.detach().numpy(), ref[0], atol=1e-5)
    # The dual numbers' derivative is the finite difference of the numpy values.
    (a,) = seed(alpha[:, None])
    cl_d, cd_d = _coefficients(DUAL, a)
    h = 1e-6
    fd = (np.array(_coefficients(NUMPY, alpha + h)) - np.array(_coefficients(NUMPY, alpha - h)))
    np.testing.assert_allclose(cl_d.d[:, 0], fd[0] / (2 * h), atol=1e-5)
    np.testing.assert_allclose(cd_d.d[:, 0], fd[1] / (2 * h), atol=1e-5)


def _vehicle_coefficients(name, alpha, elevator=0.0):
    """Lift, drag and pitching-moment coefficients of a vehicle's wing (its parameters)."""
    p = make_vehicle(name).params
    cl_att = getattr(p, "C_L0", 0.0) + p.C_L_alpha * alpha + getattr(p, "C_L_de", 0.0) * elevator
    cm_att = p.C_m0 + p.C_m_alpha * alpha + getattr(p, "C_m_de", 0.0) * elevator
    stall = dict(C_D90=p.C_D90, alpha_stall=p.alpha_stall, sharpness=p.stall_sharpness)
    cl, cd = wing.lift_drag_coefficients(NUMPY, alpha, cl_att, C_D0=p.C_D0, k_CD=p.k_CD,
                                         C_L_alpha=p.C_L_alpha, **stall)
    return cl, cd, wing.pitching_moment_coefficient(NUMPY, alpha, cm_att, **stall)


@pytest.mark.parametrize("name,elevator", [("quadplane", 0.0), ("tiltrotor", -0.3),
                                           ("tiltrotor", 0.0), ("tiltrotor", 0.3)])
def test_drag_does_not_fall_through_the_stall(name, elevator):
    """From the zero-lift angle out to ±90° the drag only grows, through the stall included
    (the attached polar's induced drag alone would fade faster than the plate's grows)."""
    p = make_vehicle(name).params
    zero_lift = -(getattr(p, "C_L0", 0.0) + getattr(p, "C_L_de", 0.0) * elevator) / p.C_L_alpha
    up = np.linspace(zero_lift, math.pi / 2, 20001)
    down = np.linspace(zero_lift, -math.pi / 2, 20001)
    for grid in (up, down):
        _, cd, _ = _vehicle_coefficients(name, grid, elevator)
        assert np.all(np.diff(cd) >= -1e-12), np.degrees(grid[1:][np.diff(cd) < -1e-12][:3])
    # Attached flow keeps the polar; square to the flow the wing is the plate.
    _, cd, _ = _vehicle_coefficients(name, np.array([zero_lift, math.pi / 2]), elevator)
    assert cd[0] == pytest.approx(p.C_D0, rel=1e-3)
    assert cd[1] == pytest.approx(p.C_D0 + p.C_D90, rel=1e-9)
    # The old blend fell here: w k C_L² + (1 − w) C_D90 sin² α, 15° → 19° on the quad-plane.
    a = np.radians([13.6, 18.7]) + zero_lift
    w = wing.attached_weight(NUMPY, a, p.alpha_stall, p.stall_sharpness)
    cl_att = p.C_L_alpha * (a - zero_lift)
    old = p.C_D0 + w * p.k_CD * cl_att**2 + (1 - w) * p.C_D90 * np.sin(a) ** 2
    if name == "quadplane":
        assert old[1] < old[0]  # what the test guards against


@pytest.mark.parametrize("name", ["quadplane", "tiltrotor"])
def test_pitching_moment_is_continuous_and_periodic_over_the_circle(name):
    p = make_vehicle(name).params
    grid = np.linspace(-math.pi, math.pi, 36001)
    _, _, cm = _vehicle_coefficients(name, grid)
    assert cm[0] == pytest.approx(cm[-1], abs=1e-12)  # the same at −180° and 180°
    # No jump anywhere: the largest step over 0.01° is a slope of at most a few per radian.
    assert np.max(np.abs(np.diff(cm))) / (grid[1] - grid[0]) < 2.0
    # The linear moment of attached flow (the sigmoid's bend ahead of the stall aside).
    attached = np.radians(np.array([-4.0, 0.0, 4.0]))
    _, _, cm = _vehicle_coefficients(name, attached)
    np.testing.assert_allclose(cm, p.C_m0 + p.C_m_alpha * attached, atol=1e-5)
    # Through the vehicle's own dynamics: flying backwards, just either side of α = ±180°.
    veh = make_vehicle(name)
    x, u = veh.trim()
    pitch = []
    for alpha in (math.pi - 1e-7, -math.pi + 1e-7):
        xs = x.copy()
        xs[6:9] = 0.0
        xs[3:6] = 10.0 * np.array([math.cos(alpha), 0.0, math.sin(alpha)])
        pitch.append(veh.dynamics(xs, u)[10])
    assert pitch[0] == pytest.approx(pitch[1], abs=1e-5)


def _wing_acceleration(veh, vel):
    x, u = veh.trim()
    xs = x.copy()
    xs[3:6] = vel
    return veh.dynamics(xs, u)[3:6] - veh.dynamics(x, u)[3:6]


def test_quadplane_hovering_in_a_vertical_climb_feels_drag_not_lift():
    """Seed 001's polar at any angle of attack gave 2.04 m/s² along the climb and 1.22 m/s²
    forward at 1 m/s (8.2 and 4.9 at 2 m/s): a vertical climb is α = −90°, far past the stall."""
    veh = make_vehicle("quadplane")
    p = veh.params
    for climb in (1.0, 2.0):
        acc = _wing_acceleration(veh, [0.0, 0.0, -climb])
        drag = 0.5 * p.rho * climb**2 * p.S * (p.C_D0 + p.C_D90) / p.mass
        assert abs(acc[0]) < 1e-9 and abs(acc[1]) < 1e-9
        assert acc[2] == pytest.approx(drag, rel=1e-6)  # down: against the climb
    # Level cruise (α = 0, attached flow) is the seed's polar.
    acc = _wing_acceleration(veh, [10.0, 0.0, 0.0])
    assert acc[0] == pytest.approx(-0.5 * p.rho * 100.0 * p.S * p.C_D0 / p.mass, rel=1e-4)


def test_tiltrotor_polar_is_unchanged_in_cruise_and_bounded_past_the_stall():
    veh = make_vehicle("tiltrotor")
    lin = veh.replace(alpha_stall=math.radians(89.0), stall_sharpness=200.0)
    x, u = veh.trim("level")
    np.testing.assert_allclose(veh.dynamics(x, u), lin.dynamics(x, u), atol=1e-3)  # α ≈ 2°
    xs = x.copy()
    xs[5] = 15.0  # falling at 15 m/s with the nose level: α ≈ 30°, stalled
    stalled, linear = veh.dynamics(xs, u), lin.dynamics(xs, u)
    assert stalled[5] > linear[5] + 2.0  # far less lift: more downward acceleration


@pytest.mark.parametrize("name", ["quadplane", "tiltrotor"])
def test_ground_effect_lifts_near_the_ground_and_vanishes_above_it(name):
    """Near the ground the rotors act as if their thrust were ``T_g/T`` times the command: the
    quad-plane's rotor speeds by its square root, the tiltrotor's ``T_m`` and ``T_n``."""
    veh = make_vehicle(name)
    x, u = veh.trim() if name == "quadplane" else veh.trim("vtol")
    d = veh.params.prop_diameter
    rows = slice(3, 6) if name == "quadplane" else slice(0, veh.n_x)  # yaw drag torque: Ω²
    for height, gain in ((0.0, 1.64), (0.5 * d, 1.0627022), (1.2 * d, 1.0),
                         (-1.0, 1.64)):  # below the ground: the ground value
        assert float(wing.ground_effect_gain(NUMPY, height, d)) == pytest.approx(gain, rel=1e-7)
        gain = float(wing.ground_effect_gain(NUMPY, height, d))
        x_near = x.copy()
        x_near[2] = veh.params.ground_height - height
        x_far = x_near.copy()
        x_far[2] = 0.0
        u_eq = u.copy()
        if name == "quadplane":
            u_eq[:4] *= math.sqrt(gain)
        else:
            u_eq[:2] *= gain
        np.testing.assert_allclose(veh.dynamics(x_near, u)[rows], veh.dynamics(x_far, u_eq)[rows],
                                   rtol=1e-6, atol=1e-9, err_msg=str(height))
    assert veh.dynamics(x, u)[5] == pytest.approx(0.0, abs=1e-9)  # trim at altitude: no gain
    np.testing.assert_allclose(float(wing.ground_effect_gain(NUMPY, 0.8, 0.91)), 1.0110878,
                               rtol=1e-6)  # seed 002 §IV.A's figure


def test_hover_near_the_ground_needs_less_rotor_speed():
    high = make_vehicle("quadplane")
    low = high.replace(ground_height=0.1)
    gain = float(wing.ground_effect_gain(NUMPY, 0.1, low.params.prop_diameter))
    np.testing.assert_allclose(low.trim()[1][:4], high.trim()[1][:4] / math.sqrt(gain),
                               rtol=1e-9)


def test_tilt_inertia_reaction_does_not_depend_on_spin_direction():
    """Rotors 1 (CCW) and 2 (CW) sit mirror-imaged at the front: the same elevation-tilt
    acceleration gives each the same pitch reaction (seed eq. 39's (−1)^i made them cancel)."""
    veh = make_vehicle("quadplane")
    x, u = veh.trim()
    base = veh.dynamics(x, u)[10]
    react = []
    for i in (4, 5, 6, 7):
        udd = np.zeros(12)
        udd[i] = 100.0
        react.append(veh.dynamics(x, u, u_ddot=udd)[10] - base)
    np.testing.assert_allclose(react, react[0], rtol=1e-12)
    assert react[0] == pytest.approx(-100.0 * veh.params.I_tilt / veh.params.I_yy, rel=1e-9)


def test_the_landing_scenario_descends_into_ground_effect():
    """The quad-plane preset's landing: flown on a vehicle 1 m up, ending in ground effect."""
    from tiltbench.eval.runs import RunSpec, fly, scenario
    from tiltbench.vehicles.quadplane_profile import LANDING_FINAL_HEIGHT, LANDING_START_HEIGHT

    sc = scenario("quadplane", "landing", "tiny")
    assert dict(sc.vehicle_overrides) == {"ground_height": LANDING_START_HEIGHT}
    assert "landing" in get_profile("quadplane").flight.preset[3]
    log = fly(RunSpec("quadplane", "piu", "landing"))  # "tiny" ends mid-descent
    height = LANDING_START_HEIGHT - log.x[:, 2]
    assert not log.terminated
    assert height[0] > 1.2 * 0.23 > height[-1]  # out of ground effect, then in it
    assert height[-1] == pytest.approx(LANDING_FINAL_HEIGHT, abs=0.03)
    # hovering on the same thrust needs the rotors slower by the gain's square root
    gain = float(wing.ground_effect_gain(NUMPY, height[-1], 0.23))
    assert gain > 1.05
    speed_ratio = log.u[-1, :4].mean() / log.u[0, :4].mean()
    assert speed_ratio == pytest.approx(gain ** -0.5, rel=0.02)


def test_an_env_given_the_landing_flies_its_vehicle_and_the_users_override_wins():
    import gymnasium as gym

    from tiltbench.eval.runs import scenario

    sc = scenario("quadplane", "landing", "tiny")
    env = gym.make("tiltbench/QuadPlane-v0", scenario=sc, action_mode="actuator")
    assert env.unwrapped.core.vehicle.params.ground_height == 1.0
    env.close()
    env = gym.make("tiltbench/QuadPlane-v0", scenario=sc, action_mode="actuator",
                   ground_height=3.0)
    assert env.unwrapped.core.vehicle.params.ground_height == 3.0
    env.close()


def test_a_network_trained_at_altitude_flies_the_landing_and_only_the_ground_is_excused():
    """airframe_hash leaves out the ground's height; any other parameter still refuses."""
    from tiltbench.allocators import make_allocator
    from tiltbench.eval.runs import RunSpec, fly

    veh = make_vehicle("quadplane")
    low = veh.replace(ground_height=1.0)
    assert low.params_hash() != veh.params_hash()  # compiled caches still tell them apart
    assert low.airframe_hash() == veh.airframe_hash() == veh.params_hash()
    assert veh.replace(mass=veh.params.mass * 1.1).airframe_hash() != veh.params_hash()
    with pytest.raises(ValueError, match="trained for other quadplane parameters"):
        make_allocator("neural", veh.replace(mass=veh.params.mass * 1.1))
    log = fly(RunSpec("quadplane", "neural", "landing", size="tiny"))
    assert not log.terminated
    assert np.all(np.isfinite(log.u))
