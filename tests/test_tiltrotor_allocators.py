"""Seed 002 allocators: RCAI, Table 3 effector sets, decoupling and minimum energy."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.allocators.edms import attainable_max, rcai
from tiltbench.allocators.nullspace import min_energy_nullspace
from tiltbench.allocators.svd import svd_decomposition
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.tiltrotor_profile import SCHEDULE

NAMES = ("T_m", "T_n", "T_b", "A_b", "A_t", "A_d")


@pytest.fixture(scope="module")
def veh():
    return make_vehicle("tiltrotor")


def test_rcai_worked_examples_eq15_to_17():
    assert rcai(15.0, 29.5) == pytest.approx(0.49, abs=0.005)  # eq. 17, "≈ 50 %"
    assert rcai(15.0, 33.0) == pytest.approx(0.545, abs=0.005)  # "54 % over 50 %"
    assert rcai(40.0, 30.0) < 0  # demand outside the attainable set
    assert attainable_max(np.array([2.0, -1.0]), np.zeros(2), -np.ones(2), np.ones(2),
                          0.0) == pytest.approx(3.0)


def test_the_model_has_the_seeds_effector_authorities(veh):
    """Seed 002 §III.B, the model calibrated to its printed figures: the ducted fan's largest
    pitch moment 29.5 N m at 10° / 10 m/s (eq. 17, ρ ≈ 50 %), the elevator's 33 N m at 45° /
    23 m/s (ρ = 54 %), and eq. 16's 10 N m for 10° of α in 0.7 s with the model's ``J_y``."""
    j_fan, j_elev = NAMES.index("T_b"), NAMES.index("A_t")
    x, u = veh.trim(tilt_deg=10.0, airspeed=10.0)
    b = veh.effectiveness(x, u)
    fan = abs(b[1, j_fan]) * veh.upper[j_fan]
    assert fan == pytest.approx(29.5, abs=0.05)
    assert rcai(15.0, fan) == pytest.approx(0.49, abs=0.005)
    x, u = veh.trim(tilt_deg=45.0, airspeed=23.0)
    b = veh.effectiveness(x, u)
    elev = abs(b[1, j_elev]) * veh.upper[j_elev]
    assert elev == pytest.approx(33.0, rel=0.01)
    assert rcai(15.0, elev) == pytest.approx(0.545, abs=0.005)
    alpha, t = np.radians(10.0), 0.7
    assert veh.params.J_y * 2 * alpha / t**2 == pytest.approx(10.0, abs=0.05)


def test_where_this_models_rcai_puts_the_elevator_switch(veh):
    """docs/physics.md: the elevator's ρ reaches 50 % for 15 N m at 21.9 m/s (Table 3 prints
    23 m/s); the fan's ρ about zero does not depend on the airspeed (49.1 % everywhere)."""
    j_fan, j_elev = NAMES.index("T_b"), NAMES.index("A_t")
    x, u = veh.trim("level")
    speeds = np.linspace(15.0, 30.0, 1501)
    rho_elev, rho_fan = [], []
    for v in speeds:
        xs = x.copy()
        xs[3:6] = x[3:6] * v / np.linalg.norm(x[3:6])
        b = veh.effectiveness(xs, u)
        rho_elev.append(rcai(15.0, abs(b[1, j_elev]) * veh.upper[j_elev]))
        rho_fan.append(rcai(15.0, abs(b[1, j_fan]) * veh.upper[j_fan]))
    switch = speeds[np.argmax(np.array(rho_elev) >= 0.5)]
    assert switch == pytest.approx(21.9, abs=0.05)
    np.testing.assert_allclose(rho_fan, 0.491, atol=0.001)


def test_channel_masks_follow_table3():
    m = SCHEDULE.mask(NAMES, "vtol")
    assert [NAMES[j] for j in np.flatnonzero(m[0])] == ["T_n"]
    assert [NAMES[j] for j in np.flatnonzero(m[1])] == ["T_b"]
    assert [NAMES[j] for j in np.flatnonzero(m[2])] == ["A_b"]
    m = SCHEDULE.mask(NAMES, "transition_2")
    assert set(np.array(NAMES)[m[2]]) == {"A_b", "T_n"}
    assert not m[:, 0].any()  # T_m in no channel


def test_min_energy_nullspace_is_the_constrained_minimum():
    rng = np.random.default_rng(0)
    B = rng.normal(size=(3, 6))
    _, null, _ = svd_decomposition(B)
    u1 = rng.normal(size=6)
    e = rng.uniform(0.5, 3.0, 6)
    u = u1 + null @ min_energy_nullspace(u1, null, e)
    np.testing.assert_allclose(B @ u, B @ u1, atol=1e-12)  # same moment (eq. 33)
    # no other null-space point has lower energy (eq. 37: stationary and convex)
    for _ in range(50):
        other = u + null @ rng.normal(size=null.shape[1]) * 0.1
        assert np.sum((e * other) ** 2) >= np.sum((e * u) ** 2) - 1e-12


@pytest.mark.slow
def test_decoupling_removes_the_cross_coupling_error(veh):
    x, u0 = veh.trim("transition_2")
    v = veh.pseudo_control(x, u0) + np.array([2.0, -1.0, 3.0])
    b = veh.effectiveness(x, u0)
    plain = make_allocator("nullspace", veh, decouple=False, minimise_energy=False)
    local_only = make_allocator("nullspace", veh, decouple=True, minimise_energy=False)
    dv = v - veh.pseudo_control(x, u0)
    err_local = np.linalg.norm(b @ (local_only.allocate(v, u0=u0, x=x).u - u0) - dv)
    # "plain" is the generalised inverse on B_real: exact to first order, no decoupling needed
    err_plain = np.linalg.norm(b @ (plain.allocate(v, u0=u0, x=x).u - u0) - dv)
    assert err_local < 1e-9 and err_plain < 1e-9
    # the uncorrected local pseudo-inverse (eq. 26 with B_local) would leave B_err Δu0
    mask = SCHEDULE.mask(NAMES, "transition_2")
    used = mask.any(axis=0)
    used[0] = False
    b_local = np.where(mask[:, used], b[:, used], 0.0)
    du0 = np.linalg.pinv(b_local) @ dv
    assert np.linalg.norm(b[:, used] @ du0 - dv) > 1e-3


def test_eq14_normalisation_is_the_pseudo_inverse_in_units_of_travel(veh):
    """Seed 002 eq. 14: ``B̃ = B W⁻¹``, ``W = diag(1/(u_max − u_min))``; the generalised inverse
    is ``Δu = W⁻¹ B̃⁺ Δv``. Without it, a thrust in newtons and a deflection in radians enter
    the minimum norm as equals. The null-space minimum energy does not depend on it (the
    minimum of ``J`` over ``{u : B u = v}`` is one point), unless a bound cuts the move."""
    x, u0 = veh.trim("transition_2")
    mask = SCHEDULE.mask(NAMES, "transition_2")
    used = mask.any(axis=0)
    used[0] = False
    u0[used] = 0.5 * (veh.lower + veh.upper)[used]  # away from the bounds (the fan idles at 0)
    b = veh.effectiveness(x, u0)
    w_inv = (veh.upper - veh.lower)[used]
    rng = np.random.default_rng(4)
    kw = dict(decouple=False, minimise_energy=False)
    seed_gi = make_allocator("nullspace", veh, **kw)
    raw_gi = make_allocator("nullspace", veh, normalise=False, **kw)
    ns, ns_raw = make_allocator("nullspace", veh), make_allocator("nullspace", veh,
                                                                      normalise=False)
    for _ in range(10):
        dv = rng.normal(size=3) * 0.5
        v = veh.pseudo_control(x, u0) + dv
        got, raw = seed_gi.allocate(v, u0=u0, x=x), raw_gi.allocate(v, u0=u0, x=x)
        assert {got.status, raw.status} <= {"optimal", "approximate"}  # nothing clipped
        want = w_inv * (np.linalg.pinv(b[:, used] * w_inv) @ dv)
        np.testing.assert_allclose(got.u[used] - u0[used], want, atol=1e-10)
        np.testing.assert_allclose(raw.u[used] - u0[used], np.linalg.pinv(b[:, used]) @ dv,
                                   atol=1e-10)
        assert np.max(np.abs(got.u - raw.u)) > 1e-4  # the weighting moves the answer
        a, c = ns.allocate(v, u0=u0, x=x), ns_raw.allocate(v, u0=u0, x=x)
        if "shortened" not in a.message and "shortened" not in c.message:
            # equal up to the energy coefficients, read at the decoupled point (which moves)
            np.testing.assert_allclose(a.u, c.u, atol=1e-6)


def test_energy_index_is_eq35_over_the_moment_effectors(veh):
    x, u = veh.trim("transition_2")
    coeff = veh.energy_coefficients(x, u)
    assert veh.allocation_energy_index(x, u) == pytest.approx(0.5 * np.sum((coeff * u)[1:] ** 2))
    xs, us = np.stack([x, x]), np.stack([u, u * 0.5])
    got = veh.allocation_energy_index(xs, us)
    assert got.shape == (2,) and got[1] == pytest.approx(
        0.5 * np.sum((veh.energy_coefficients(x, us[1]) * us[1])[1:] ** 2))


def test_minimum_energy_uses_less_energy_for_the_same_moment(veh):
    """The eq. 35 index never rises. The model's electrical power falls only slightly on
    average: ``T_m`` (held) dominates it, and differential thrust ``T_n`` adds thrust on one
    rotor and removes it on the other, so in the Table 4 model it costs power only at second
    order, while eq. 34 charges it linearly."""
    x, u0 = veh.trim("transition_2")
    rng = np.random.default_rng(1)
    no_energy = make_allocator("nullspace", veh, minimise_energy=False)
    with_energy = make_allocator("nullspace", veh)
    p_a = p_b = 0.0
    for _ in range(20):
        v = veh.pseudo_control(x, u0) + rng.normal(size=3) * 2.0
        a = no_energy.allocate(v, u0=u0, x=x)
        b = with_energy.allocate(v, u0=u0, x=x)
        coeff = veh.energy_coefficients(x, u0)
        j_a = 0.5 * np.sum((coeff * a.u)[1:] ** 2)
        j_b = 0.5 * np.sum((coeff * b.u)[1:] ** 2)
        assert j_b <= j_a + 1e-9  # the eq. 35 index never rises
        np.testing.assert_allclose(b.achieved, a.achieved, atol=0.05)  # same moment
        p_a += veh.power(x, a.u).sum()
        p_b += veh.power(x, b.u).sum()
    assert p_b <= p_a


def test_edms_selects_the_table3_effectors(veh):
    edms = make_allocator("edms", veh)
    x, u0 = veh.trim("vtol")
    edms.allocate(veh.pseudo_control(x, u0) + 1.0, u0=u0, x=x)
    assert set(edms.last_active) == {"T_n", "T_b", "A_b"}
    x, u0 = veh.trim("level")
    res = edms.allocate(veh.pseudo_control(x, u0) + 1.0, u0=u0, x=x)
    assert set(edms.last_active) == {"T_n", "A_t", "A_d"}
    assert res.u[2] == 0.0 and res.u[3] == 0.0  # fan neutral once it has left
    assert edms.last_rcai["pitch"]["A_t"] >= 0.5
    assert "T_m" not in edms.last_active  # the outer loop's


def test_edms_follows_the_rcai_rule_in_transition(veh):
    """A surface joins when its thrust-vectoring partner's ρ is below the margin (and the
    surface has authority); the partner stays while the surface alone is below it."""
    x, u0 = veh.trim("transition_2")
    for demand in (None, (15.0, 15.0, 15.0)):
        edms = make_allocator("edms", veh, demand=demand)
        edms.allocate(veh.pseudo_control(x, u0), u0=u0, x=x)
        for ch, tv, sf in (("roll", "T_n", "A_d"), ("pitch", "T_b", "A_t")):
            rho = edms.last_rcai[ch]
            assert (sf in edms.last_active) == (rho[tv] < 0.5 or rho[sf] >= 0.5)
            if rho[sf] < 0.5:
                assert tv in edms.last_active
    # with the seed's 15 N m pitch demand the fan alone is not enough: the elevator joins
    assert "A_t" in edms.last_active


def test_edms_validates_its_options(veh):
    with pytest.raises(ValueError, match="inner"):
        make_allocator("edms", veh, inner="edms")
    with pytest.raises(ValueError, match="margin"):
        make_allocator("edms", veh, margin=1.5)
    with pytest.raises(ValueError, match="demand"):
        make_allocator("edms", veh, demand=(1.0, 2.0))


@pytest.mark.parametrize("options", [{"decouple": False}, {"minimise_energy": False},
                                     {"schedule": False}, {"normalise": False},
                                     {"decouple": False, "minimise_energy": False}])
def test_nullspace_options_equal_through_the_batch_and_the_single_call(options):
    """Every option set of the compiled solve: the batch rows equal single calls, in every
    flight phase (states drawn across the transition)."""
    from tiltbench.allocators.batch import BatchAllocator
    from tiltbench.vehicles.profile import get_profile

    veh = make_vehicle("tiltrotor")
    prof = get_profile(veh)
    rng = np.random.default_rng(2)
    x, u0, dem = prof.sampling.sampler(veh, rng, 40, prof.sampling.ranges)
    batch = BatchAllocator([make_allocator("nullspace", veh, **options) for _ in range(40)])
    assert batch.compiled
    single = make_allocator("nullspace", veh, **options)
    got = batch.allocate(np.arange(40), dem, u0, x)
    phases = set()
    for i in range(40):
        want = single.allocate(dem[i], u0=u0[i], x=x[i])
        np.testing.assert_allclose(got.u[i], want.u, rtol=0, atol=1e-12)
        assert got.status[i] == want.status
        phases.add(want.message.split()[1].rstrip(':;'))
    assert len(phases) >= 3, phases
