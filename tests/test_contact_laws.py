"""The contact-law registry (crushbed.physics.contact_laws.LAWS; thesis ch. 3, SPEC 2): the ball
kernel's compiled law is its numpy reference, and a law registered at run time runs a scene end
to end on ball without touching any other module (as a failure criterion does)."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit

from crushbed.cli import main
from crushbed.engines import make_engine
from crushbed.engines.ball import law as kernel_law
from crushbed.errors import SceneError
from crushbed.model import Bed, disc_masses
from crushbed.physics import contact_laws, linear_law
from crushbed.scenes.scene import load_scene

KN = 1.0e9


@njit(cache=True)
def _contact(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    n = d.shape[0]
    out = np.empty((7, n))
    for q in range(n):
        res = kernel_law.contact(law, pa, q, pb, q, d[q], reff[q], vn[q], vt[q], mstar[q],
                                 fs_old[q], fn_old[q], h)
        for c in range(7):
            out[c, q] = res[c]
    return out


def test_the_compiled_linear_law_is_its_numpy_reference_to_the_bit():
    rng = np.random.default_rng(3)
    n = 2000
    pa = np.column_stack([rng.uniform(1e8, 1e10, n), rng.uniform(1e8, 1e10, n),
                          rng.uniform(0, 1, n), rng.uniform(0, 1e5, n)])
    pb = np.column_stack([rng.uniform(1e8, 1e10, n), rng.uniform(1e8, 1e10, n),
                          rng.uniform(0, 1, n), rng.uniform(0, 1e5, n)])
    d, vn, vt = rng.uniform(0, 1e-2, n), rng.normal(0, 1, n), rng.normal(0, 1, n)
    mstar, fs_old = rng.uniform(1e3, 1e6, n), rng.normal(0, 1e7, n)
    law = linear_law.LINEAR.make_settings(dataclasses.make_dataclass("D", ["contact"])(0.3))
    reff, fn_old = rng.uniform(1.0, 10.0, n), rng.uniform(0, 1e7, n)
    got = _contact(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, 8e-3)
    want = linear_law.force(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, 8e-3)
    assert np.any(want[5] == 0.0) and np.any(want[6] > 0), "slipping and sticking both tried"
    for c, name in enumerate(("fn", "fs", "fn_t", "fs_t", "c_n", "c_s", "slip")):
        np.testing.assert_array_equal(got[c], want[c], err_msg=name)


# --- a toy law, registered here: a frictionless, undamped normal spring STIFF times the
# linear law's series stiffness, so that a head-on impact lasts pi sqrt(m* / (STIFF k_n)) and
# rebounds at the speed it came in (e = 1 whatever the scene's contact damping)
STIFF = 4.0


class Toy(NamedTuple):
    zeta: float


class ToyKernel:
    @staticmethod
    def contact(law, pa, a, pb, b, d, reff, vn, vt, mstar, fs_old, fn_old, h):
        k = STIFF * pa[a, 0] * pb[b, 0] / (pa[a, 0] + pb[b, 0])
        fn = k * d
        return fn, 0.0, fn, 0.0, 0.0, 0.0, 0.0

    @staticmethod
    def stored(law, pa, a, pb, b, fn, fs, d, reff, vt, h):
        return 0.5 * fn * d

    @staticmethod
    def normal_stiffness(law, pa, a, pb, b, d, reff):
        return STIFF * pa[a, 0] * pb[b, 0] / (pa[a, 0] + pb[b, 0])


def _series(pa, pb):
    return STIFF * linear_law.series(np.asarray(pa)[..., 0], np.asarray(pb)[..., 0])


def _toy_force(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    fn = _series(pa, pb) * d
    zero = np.zeros_like(fn)
    return fn, zero, fn, zero, zero, zero, zero


TOY = contact_laws.ContactLaw(
    name="toy_stiff",
    description="a test's law: a frictionless, undamped normal spring",
    columns=("kn",), settings=Toy, make_settings=lambda damping: Toy(float(damping.contact)),
    kernel=ToyKernel,
    force=_toy_force,
    normal_force=lambda pa, pb, d, r: _series(pa, pb) * d,
    normal_energy=lambda pa, pb, d, r: 0.5 * _series(pa, pb) * d * d,
    normal_stiffness=lambda pa, pb, d, r: _series(pa, pb) * np.ones_like(d),
    contact_share=lambda pa, pb, d, r: linear_law.contact_share(pa, pb, d, r),
    step_stiffness=lambda materials, r: STIFF * max(m.kn for m in materials),
    restitution=lambda zeta: 1.0,
)

SCENE = """\
[scene]
name = "impact"
cycles = 10

[materials.glass]
kn = 1.0e9
ks = 1.0e9
friction = 0.5

[box]
x0 = 0.0
x1 = 400.0
y0 = 0.0
y1 = 200.0
material = "glass"

[bed]
material = "glass"
discs = [[188.0, 100.0, 10.0], [212.0, 100.0, 10.0]]

[damping]
global = 0.0
contact = 0.3

[timestep]
frac = 0.01

[motion]
velocity_cap = 0.0

[breakage]
enabled = false
"""


@pytest.fixture
def toy(tmp_path):
    contact_laws.register(TOY)
    path = tmp_path / "impact.toml"
    path.write_text(SCENE)
    yield path
    contact_laws.unregister(TOY.name)


def _impact(path, law: str, speed: float = 2.0):
    """A head-on impact of the scene's two discs at `speed` each on ball: (contact duration,
    rebound speed / approach speed, a disc's mass)."""
    scene = load_scene(path, {"scene.contact_law": law})
    bed = scene.bed
    scene = dataclasses.replace(scene, bed=Bed(bed.x, bed.r, bed.material,
                                               v=[[speed, 0.0], [-speed, 0.0]]))
    engine = make_engine(scene, "ball")
    touching = 0
    for _ in range(20000):
        engine.step(1)
        x = engine.discs()["x"]
        if np.hypot(*(x[1] - x[0])) < 20.0:
            touching += 1
        elif touching:
            break
    v = engine.discs()["v"]
    mass = disc_masses(scene.materials, bed.r, bed.material)[0]
    return touching * engine.dt, (v[1, 0] - v[0, 0]) / (2.0 * speed), mass


def test_a_law_registered_at_run_time_sets_the_impact_it_should(toy):
    duration, rebound, m = _impact(toy, "toy_stiff")
    k = STIFF * KN / 2.0
    assert duration == pytest.approx(math.pi * math.sqrt(0.5 * m / k), rel=0.02)
    assert rebound == pytest.approx(1.0, abs=1e-3)  # no dashpot, whatever the scene's
    # the same impact by BALL's law: a spring STIFF times softer with its dashpot at 0.3 of
    # critical, so the overlap lasts pi / omega_d, omega_d = omega sqrt(1 - 0.3^2)
    duration_lin, rebound_lin, _ = _impact(toy, "linear")
    omega = math.sqrt(KN / 2.0 / (0.5 * m))
    assert duration_lin == pytest.approx(math.pi / (omega * math.sqrt(1 - 0.3**2)), rel=0.02)
    assert rebound_lin == pytest.approx(linear_law.restitution(0.3), rel=0.03)


def test_a_law_registered_at_run_time_runs_a_scene_end_to_end(toy, tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(toy), "--set", "scene.contact_law=toy_stiff", "--cycles", "200",
                 "--out", str(out), "--no-figures", "--quiet"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["scene"]["scene"]["contact_law"] == "toy_stiff"
    assert info["engine"]["contact_law"] == "toy_stiff"
    assert (out / "history.csv").exists()


def test_an_unknown_law_is_a_one_line_error_naming_the_key(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE + '\n')
    with pytest.raises(SceneError, match="contact_law") as e:
        load_scene(path, {"scene.contact_law": "hertz"})
    assert "\n" not in str(e.value) and "linear" in str(e.value)


def test_register_refuses_a_taken_name_or_settings_type():
    with pytest.raises(ValueError, match="already registered"):
        contact_laws.register(linear_law.LINEAR)
    with pytest.raises(ValueError, match="settings type"):
        contact_laws.register(dataclasses.replace(linear_law.LINEAR, name="linear_again"))
    with pytest.raises(ValueError, match="Material fields"):
        dataclasses.replace(TOY, columns=("youngs_modulus",))
    assert contact_laws.DEFAULT == "linear" == next(iter(contact_laws.LAWS))
