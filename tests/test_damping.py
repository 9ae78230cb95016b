"""The ball engine's implicit contact dashpots (engines/ball/step.py; thesis ch. 3 eq. 3.4-3.5,
SPEC 2-3; docs/stability.md "Implicit contact dashpots"): stable at the thesis's step for discs
whose contacts stick, the right restitution for single impacts, and no energy created.

Each disc's dashpots see its own velocity at mid-step, (v(n-1/2) + v(n+1/2)) / 2, and its
neighbours' at n-1/2, its share of a disc-disc dashpot weighted by m_i / m*: over the bed that is
central differences with time-centred dashpots plus an added inertia h (D - C) / 2 >= 0, so the
dashpots cannot lower the undamped limit omega h < 2 (timestep.stuck_spin_step).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import floor, make_scene, material, run_until_apart

from crushbed.analysis import stability as st
from crushbed.engines import make_engine
from crushbed.errors import SimulationError
from crushbed.model import disc_masses
from crushbed.physics.energy import kinetic_energy
from crushbed.physics.timestep import frac_step, stuck_spin_step
from crushbed.scenes.builder import SceneBuilder


@pytest.mark.parametrize("n", [4, 6])
def test_caged_disc_with_stuck_contacts_is_stable_at_frac_0_2(n):
    """A disc held by n contacts that cannot slip (neighbours immovable), at the FRAC 0.2 rule
    (f = 1): its spin decays with the implicit dashpots and grows with BALL's explicit ones.
    The implicit limit is the undamped one, omega h = 2 with omega^2 = n k / m:
    f = 1 / (0.2 sqrt(n)) = 2.5 (n = 4) and 2.04 (n = 6), and the engine follows it to 5 %."""
    assert st.caged_disc_growth(n, 1.0) < 1e-3
    assert st.caged_disc_growth(n, 1.0, implicit=False) > 1e3
    f_crit = st.rotation_limit(n)
    assert f_crit == pytest.approx(1.0 / (0.2 * math.sqrt(n)))
    assert st.caged_disc_growth(n, 0.95 * f_crit) < 1.0
    assert st.caged_disc_growth(n, 1.05 * f_crit) > 1.0


def test_frictional_caged_disc_does_not_chatter_at_frac_0_2():
    """With slip allowed, BALL's explicit dashpots leave a caged disc with 6 contacts
    chattering at the FRAC rule (its spin flips sign every step, bounded by slip); the
    implicit ones let it come to rest."""
    explicit = st.caged_disc(6, 1.0, cohesion=0.0, implicit=False)
    explicit.step(800)
    assert st.chatter_speed(explicit) > 0.1
    implicit = st.caged_disc(6, 1.0, cohesion=0.0)
    implicit.step(800)
    assert st.chatter_speed(implicit) == 0.0


@pytest.mark.parametrize("kind, n", [("hex", 6), ("square", 4)])
def test_pair_modes_of_a_lattice_with_every_contact_stuck(kind, n):
    """Neighbours that move too (a periodic lattice of equal discs, every contact stuck): the
    fastest mode is every disc turning the same way, each contact sliding by 2 R w,
    omega^2 = 2 n k / m. The engine's scheme (linearised, crushbed.analysis.stability) is
    stable up to its undamped limit f = 1 / (0.2 sqrt(2 n)) (1.44 for the hexagonal lattice);
    the explicit dashpots' limit is stuck_spin_step's, and plain Jacobi (weight 1, each disc's
    plain share of its dashpots) falls below f = 1: lagged neighbours leave it with an
    explicit part that lowers the limit, which the m_i / m* weights remove."""
    contacts = st.lattice(kind, 4, 4)
    r = np.full(16, 10.0)
    m = math.pi * r**2 * st.DENSITY
    args = (m, 0.5 * m * r**2, r, contacts)
    implicit = st.step_limit(*args, "implicit", tol=1e-3)
    assert implicit == pytest.approx(st.rotation_limit(n, caged=False), abs=2e-3)
    assert implicit == pytest.approx(1.0 / (0.2 * math.sqrt(2 * n)), abs=2e-3)
    explicit = st.step_limit(*args, "explicit", tol=1e-3)
    assert explicit == pytest.approx(st.rotation_limit(n, implicit=False, caged=False), abs=2e-3)
    assert st.step_limit(*args, "jacobi", tol=1e-2) < 1.0 < implicit


def test_jammed_standard_bed_with_every_contact_stuck_is_stable_at_frac_0_2():
    """The standard scene at friction 1.0 jammed (19.5K cycles), its top wall stopped and every
    contact made unable to slip, a random spin added: at the FRAC rule (f = 1) the motion
    decays with the implicit dashpots and runs away with the explicit ones; the linearised
    scheme agrees (its limits on this bed: about 2 and 0.65), and at f = 1.5 the engine is
    still stable."""
    scene, state = st.jammed_standard(1.0, seed=0)
    assert st.stuck_bed_growth(scene, state, 1.0) < 1e-2
    assert st.stuck_bed_growth(scene, state, 1.5) < 1e-2
    assert st.stuck_bed_growth(scene, state, 1.0, implicit=False) > 1e3
    eng = make_engine(scene, "ball")
    eng.set_state(state)
    eng.step(1)
    mass, inertia, r, contacts = st.stuck_contacts(eng)
    assert len(contacts) > 150
    M, K, C, D = st.dashpot_matrices(mass, inertia, r, contacts)
    h = frac_step(float(mass.min()), st.K0, 0.2)
    assert st.spectral_radius(M, K, C, D["implicit"], h, 0.5) <= 1.0 + 1e-6
    assert st.spectral_radius(M, K, C, D["explicit"], h, 0.5) > 1.01


def test_no_substeps_warning_at_frac_0_2_for_either_friction():
    """The standard scene at FRAC 0.2 is below the implicit dashpots' stuck-contact limit
    (FRAC 0.289) at friction 0.05 and 1.0; FRAC 0.4 at friction 1.0 is not, and says how many
    sub-steps bring it under; BALL's explicit dashpots still warn at FRAC 0.2."""
    from crushbed.scenes.scene import load_scene

    high = {"materials.disc.friction": 1.0, "materials.wall.friction": 1.0}
    assert make_engine(load_scene("standard")).warnings == []
    assert make_engine(load_scene("standard", high)).warnings == []
    coarse = make_engine(load_scene("standard", {**high, "timestep.frac": 0.4}))
    assert any("substeps = 2" in w for w in coarse.warnings)
    old = make_engine(load_scene("standard", {**high,
                                              "engine.ball.implicit_dashpots": False}))
    assert any("substeps = 2" in w for w in old.warnings)
    assert stuck_spin_step(1.0, 1.0, 0.5, 6) / frac_step(1.0, 1.0, 1.0) == pytest.approx(
        1.0 / math.sqrt(12.0))


def _restitution_tolerance(zeta: float, omega_dt: float) -> float:
    """|e / e_exact - 1| for one impact with mid-step dashpots. Inside the contact the scheme is
    second order (central differences with a time-centred dashpot); what is first order is that
    the contact starts and ends inside a step. Summed over the contact, the dashpot's impulse is
    c (d(n0) + d(n0 - 1)) / 2 - c (d(N) + d(N + 1)) / 2, d the overlap at the steps either side
    of the touch and of the release: off by up to c v dt / 2 at each end instead of 0. At the
    release that moves e by up to (c / m*) dt / 2 = zeta omega dt of itself; at the touch too,
    since the change there leaves the (linear) contact scaled by e. So |e / e_exact - 1| <=
    2 zeta omega dt to first order (measured over the phase of the touch within a step, FRAC
    0.002, zeta 0.6: e / e_exact from 0.9982 to 1.0036, inside 2 zeta omega dt = 5.4e-3), plus
    a second-order part below 1e-4 here."""
    return 2.0 * zeta * omega_dt + 1e-4


@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.6])
def test_disc_on_a_wall_restitution(zeta):
    """A disc dropped normally on a wall: restitution exp(-pi zeta / sqrt(1 - zeta^2)) with
    omega = sqrt(k / m) (k the series stiffness, m* = m against a wall), to
    _restitution_tolerance; the contact lasts pi / (omega sqrt(1 - zeta^2)) to 2 steps."""
    scene = make_scene([[0, 1.001]], [1.0], v=[[0.0, -1.0]], walls=[floor()],
                       materials=[material(kn=1e7, density=1.0)], zeta=zeta, frac=0.002)
    eng = make_engine(scene, "ball")
    steps = run_until_apart(eng)
    omega = math.sqrt(0.5e7 / math.pi)
    e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert eng.discs()["v"][0, 1] == pytest.approx(
        e, rel=_restitution_tolerance(zeta, omega * eng.dt))
    assert steps * eng.dt == pytest.approx(math.pi / (omega * math.sqrt(1 - zeta**2)),
                                           abs=2 * eng.dt)


@pytest.mark.parametrize("frac", [0.002, 0.2])
@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.6])
def test_two_unequal_discs_restitution_and_momentum(zeta, frac):
    """Two discs of mass ratio 1:9 head on: the restitution of the reduced mass m*, to
    _restitution_tolerance at FRAC 0.002, and momentum conserved to rounding at any step (at
    FRAC 0.2 too): the weights m_i / m* make the scheme, for one contact, exactly central
    differences with a time-centred dashpot (the added inertia vanishes on motion about the
    pair's centre of mass). Weight 1 (plain Jacobi) gave 2-8 % of the impulse here at FRAC 0.2."""
    r2 = 1.0 / 3.0
    scene = make_scene([[0, 0], [1.0 + r2 + 0.05, 0]], [1.0, r2], v=[[1.0, 0], [-1.0, 0]],
                       materials=[material(kn=1e6, density=1.0)], zeta=zeta, frac=frac)
    eng = make_engine(scene, "ball")
    m = np.pi * np.array([1.0, r2**2])
    p0 = (m[:, None] * eng.discs()["v"]).sum(axis=0)
    run_until_apart(eng)
    d = eng.discs()
    np.testing.assert_allclose((m[:, None] * d["v"]).sum(axis=0), p0, atol=1e-12)
    if frac < 0.01:
        mstar = m[0] * m[1] / (m[0] + m[1])
        omega = math.sqrt(0.5e6 / mstar)
        e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
        assert (d["v"][1, 0] - d["v"][0, 0]) / 2.0 == pytest.approx(
            e, rel=_restitution_tolerance(zeta, omega * eng.dt))


def _energy(eng) -> tuple[float, float]:
    """Kinetic and elastic energy of a ball engine's bed (springs k/2 in series: every body
    here has stiffness 1.5e9), from its public discs and contacts."""
    d = eng.discs()
    m = disc_masses(eng.scene.materials, d["r"], d["material"])
    c = eng.contacts()
    u = c.unique()
    return (kinetic_energy(m, d["r"], d["v"], d["w"]),
            float(np.sum(c.fn[u] ** 2 + c.fs[u] ** 2) / (2 * 0.75e9)))


def _energy_trace(eng, stretches: int, cycles: int) -> np.ndarray:
    """The bed's kinetic + elastic energy after one cycle and after each of `stretches`
    stretches of `cycles` cycles."""
    eng.step(1)
    energy = [sum(_energy(eng))]
    for _ in range(stretches):
        eng.step(cycles)
        energy.append(sum(_energy(eng)))
    return np.array(energy)


@pytest.fixture(scope="module")
def released_bed():
    """The stability maps' two-size bed, consolidated at rest, its discs swollen by 1 % of
    their radii so that it starts pressed: released in its box, nothing moves the walls."""
    x, r, box = st.consolidated_bed(st.BedSpec(), 0.25)
    return x, np.asarray(r) * 1.01, box


@pytest.mark.parametrize("friction, cohesion", [(0.0, 0.0), (0.05, 0.0), (1.0, 0.0),
                                                (1.0, 1e30)])
def test_a_released_bed_only_loses_energy(released_bed, friction, cohesion):
    """No wall moves and no global damping: the bed's kinetic + elastic energy, every 25
    cycles over 1500 at the FRAC 0.2 rule, never rises by more than 1e-4 of itself (the scheme
    dissipates its own discrete energy, 1/2 v (M + h (D - C) / 2 - h^2 K / 4) v + 1/2 x K x,
    at the rate h v C v exactly for stuck linear contacts; kinetic + elastic energy differs from
    it by a part of the kinetic energy, measured at up to 2.5e-5 of the total), frictionless,
    sliding or stuck. (BALL's explicit dashpots, stuck: the same bed runs away.)"""
    x, r, box = released_bed

    def engine(implicit):
        scene = (SceneBuilder("release", engine_options={"implicit_dashpots": implicit,
                                                         "check_step": False})
                 .material("disc", st.K0, friction=friction, cohesion=cohesion,
                           density=st.DENSITY)
                 .material("wall", st.K0, friction=friction, cohesion=cohesion,
                           density=st.DENSITY)
                 .box(*box, material="wall").bed(x, r, material="disc")
                 .timestep(frac=0.2).damping(global_=0.0, contact=0.5).no_breakage()
                 .velocity_cap(0.0).build(check_geometry=False))
        return make_engine(scene, "ball")

    energy = _energy_trace(engine(True), 60, 25)
    assert np.all(np.diff(energy) <= 1e-4 * energy[:-1])
    assert energy[-1] < 0.9 * energy[0]  # and it does lose some (a frictional bed jams)
    if cohesion > 0:
        old = engine(False)
        old.step(1)
        e0 = sum(_energy(old))
        try:
            old.step(1500)
            ran_away = sum(_energy(old)) > 10 * e0
        except SimulationError:  # a detector stopped the runaway
            ran_away = True
        assert ran_away


def test_jammed_bed_left_alone_keeps_its_energy_to_rounding():
    """The jammed standard bed at friction 1.0 with the top wall stopped, standard damping:
    its energy (nearly all elastic) does not rise, to 1e-6 every 10 cycles."""
    scene, state = st.jammed_standard(1.0, seed=0)
    eng = make_engine(scene, "ball")
    eng.set_state(state)
    eng.set_wall_motion(scene.wall_index("top"), np.zeros(2), 0.0)
    energy = _energy_trace(eng, 100, 10)
    assert np.all(np.diff(energy) <= 1e-6 * energy[:-1])
    assert energy[-1] <= energy[0]


def test_without_dashpots_the_two_schemes_agree():
    """With zeta = 0 the implicit law of motion (a 3x3 solve per disc) is eq. 3.4-3.5 as BALL
    writes it (implicit_dashpots = false), to rounding."""
    kw = dict(v=[[1.0, 0], [-1.0, 0]], materials=[material(kn=1e6, density=1.0)], frac=0.05,
              zeta=0.0, alpha=0.5)
    a = make_engine(make_scene([[0, 0], [2.05, 0]], [1.0, 1.0], **kw), "ball")
    b = make_engine(make_scene([[0, 0], [2.05, 0]], [1.0, 1.0],
                               engine_options={"implicit_dashpots": False}, **kw), "ball")
    a.step(300)
    b.step(300)
    np.testing.assert_allclose(a.discs()["v"], b.discs()["v"], rtol=1e-12, atol=1e-14)


def test_sweeps_converge_to_dashpots_centred_on_both_discs():
    """A free cluster pressed at the start (a disc touching three others, contacts stuck, FRAC
    0.2, no walls, no global damping): time-centred dashpots on both discs conserve momentum
    exactly, the per-disc solve alone (dashpot_sweeps = 0) only for a single contact. Each
    Jacobi sweep shrinks the momentum error (by about 3 here) and 20 take it to rounding: the
    sweeps converge to the centred scheme (crushbed.engines.ball.step.advance)."""
    x = [[0.0, 0.0], [1.99, 0.0], [-1.0, 1.72], [-0.95, -1.8]]
    r = [1.0, 1.0, 1.0, 0.9]
    v = [[0.3, 0.1], [-1.0, 0.0], [0.5, -1.0], [0.3, 1.0]]
    m = np.pi * np.array(r) ** 2
    errors = []
    for sweeps in (0, 1, 2, 5, 20):
        scene = make_scene(x, r, v=v, w=[0.0, 1.0, -1.0, 0.5], zeta=0.5, frac=0.2,
                           materials=[material(kn=1e6, friction=1.0, cohesion=1e30)],
                           engine_options={"dashpot_sweeps": sweeps}, check_geometry=False)
        eng = make_engine(scene, "ball")
        eng.step(30)
        errors.append(np.hypot(*(m[:, None] * eng.discs()["v"]).sum(axis=0)
                               - (m[:, None] * np.array(v)).sum(axis=0)))
    assert errors[0] > 0.1
    assert all(b < 0.5 * a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 1e-8
