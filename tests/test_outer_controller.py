"""``rw+outer`` (App. H): u(k) = sat_nu(K T xi(k)) from the section of step k, applied in step
k+1; the compiled law's section snapshot; the encoders' height-change estimate."""

import json

import numpy as np
import pytest

from poincare.rollouts import section_reading, _walked_height_changes
from robustwalk.bezier import N_COEFF
from robustwalk.controllers import outer_design
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers import outputs as O
from robustwalk.controllers.outer import OuterLoop, parse_design
from robustwalk.controllers.outer_section import section_state
from robustwalk.kinematics import height_change_estimate
from robustwalk.controllers.update_law import ROWS, control_coefficients
from robustwalk.gait import load_gait
from robustwalk.gait.start import design_start, detailed_start
from robustwalk.simulator import DesignModel, DetailedModel, simulate
from robustwalk.terrain import parse_terrain
from robustwalk.walk import main as walk_main

NU = np.radians(5.14)


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def _walk(gait, model, ctrl, steps, terrain="flat"):
    ter = parse_terrain(terrain)
    if model == "design":
        return simulate(DesignModel(), ctrl, design_start(gait, ter), terrain=ter, steps=steps)
    return simulate(DetailedModel(), ctrl, detailed_start(gait, ter)[0], terrain=ter, steps=steps)


@pytest.fixture(scope="module")
def x_star(gait):
    """x+* per (model, delay): rw's section reading of step 1 on flat ground (close to the
    rollouts' nominal section; any fixed vector would do for these tests)."""
    cache = {}

    def get(model, delay):
        if (model, delay) not in cache:
            tr = _walk(gait, model, make_controller("rw", gait, model=model), 2)
            cache[model, delay] = section_state(*section_reading(tr, 1, delay))
        return cache[model, delay]
    return get


def _design(K, x_star, delay=0.15, projection=None, nu=NU):
    d = {"K": np.asarray(K).tolist(), "nu_rad": float(nu),
         "section": {"delay": delay, "x_star": np.asarray(x_star).tolist()}}
    if projection is not None:
        d["projection"] = np.asarray(projection).tolist()
    return d


@pytest.mark.parametrize("model", ["design", "detailed"])
def test_zero_gain_walks_bit_identically_to_rw(gait, x_star, model):
    """K = 0: the snapshot is taken (on) but nothing else changes: the same q, dq, torques as
    rw, sample for sample; rw itself keeps the snapshot off."""
    rw = make_controller("rw", gait, model=model)
    assert rw.params[O.K_SNAP_DELAY] == O.SNAP_OFF
    ref = _walk(gait, model, rw, 3)
    c = make_controller("rw+outer", gait, model=model,
                        gain=_design(np.zeros((2, 15)), x_star(model, 0.15)))
    assert isinstance(c, OuterLoop) and c.mode == "RW"
    assert c.params[O.K_SNAP_DELAY] == 0.15 and c.detailed_mods == (model == "detailed")
    tr = _walk(gait, model, c, 3)
    assert ref.outcome == tr.outcome == "completed" and tr.steps == 3
    np.testing.assert_array_equal(tr.q, ref.q)
    np.testing.assert_array_equal(tr.dq, ref.dq)
    np.testing.assert_array_equal(tr.u, ref.u)
    assert [e["k"] for e in c.log] == [0, 1, 2]  # a section per step, none missed
    assert all(np.array_equal(u, np.zeros(2)) for u in c.applied)


@pytest.mark.parametrize("delay", [0.15, 0.2])
def test_kernel_snapshot_is_the_rollouts_section(gait, x_star, delay):
    """Detailed model: x+(k) the controller used is exactly section_state of the recorded
    reading poincare.rollouts.section_reading(tr, k, delay) reads (the first sample at or after the
    delay, in step k), for every step."""
    xs = x_star("detailed", 0.15)
    c = make_controller("rw+outer", gait, model="detailed",
                        gain=_design(np.zeros((2, 15)), xs, delay=delay))
    tr = _walk(gait, "detailed", c, 3)
    assert tr.steps == 3 and [e["k"] for e in c.log] == [0, 1, 2]
    for e in c.log:
        q, dq = section_reading(tr, e["k"], delay)
        np.testing.assert_array_equal(e["xi"][:12], section_state(q, dq) - xs)
    # the snapshot is of a reading inside its own step, later than the delay by < 1 ms
    i = int(np.searchsorted(tr.t, tr.step_start_times[1] + delay - 1e-9))
    assert tr.step[i] == 1 and -1e-9 <= tr.t[i] - tr.step_start_times[1] - delay < 1e-3 + 1e-9


def test_realistic_sensing_snapshots_the_sensed_reading(gait, x_star):
    """sensing="realistic": the snapshot is the law's own estimate (encoder-quantised angles,
    filtered numerical rates), not the simulator's exact reading."""
    xs = x_star("design", 0.15)
    c = make_controller("rw+outer", gait, model="design", sensing="realistic",
                        gain=_design(np.zeros((2, 15)), xs))
    tr = _walk(gait, "design", c, 2)
    assert [e["k"] for e in c.log] == [0, 1]
    res = c.params[O.K_RES:O.K_RES + 13]
    for e in c.log:
        q, dq = section_reading(tr, e["k"], 0.15)
        qq = np.where(res > 0, res * np.floor(q / np.where(res > 0, res, 1.0) + 0.5), q)
        np.testing.assert_array_equal(e["xi"][:6] + xs[:6], section_state(qq, dq)[:6])
        rates = e["xi"][6:12] + xs[6:12]
        assert not np.array_equal(rates, section_state(q, dq)[6:])  # filtered, not exact
        np.testing.assert_allclose(rates, section_state(q, dq)[6:], rtol=0.1, atol=0.5)


def test_u_is_sat_K_T_xi_and_acts_in_the_next_step(gait, x_star):
    """Design model onto a 2 cm rise (so d(k) != 0): u(k) logged = clip(K T xi(k), -nu, nu)
    rebuilt by hand from the recorded section readings, v(k) = u(k-1) and the encoders' d(k);
    step k+1's Bezier coefficients are the nominal ones plus control_coefficients(u(k));
    step 0 (u = 0) is rw's, sample for sample, and step 1 (u(0) != 0) is not."""
    xs = x_star("design", 0.15)
    rng = np.random.default_rng(3)
    T = rng.normal(size=(5, 15))
    K = 0.02 * rng.normal(size=(2, 5))
    c = make_controller("rw+outer", gait, model="design", gain=_design(K, xs, projection=T))
    alphas = []
    hook = c.on_step

    def recording(sensors):
        hook(sensors)
        alphas.append(c.alpha.copy())
    c.on_step = recording
    tr = _walk(gait, "design", c, 4, terrain="step:0.02")
    assert tr.outcome == "completed" and tr.steps == 4
    ter = parse_terrain("step:0.02")
    assert max(_walked_height_changes(tr, ter)) == pytest.approx(0.02)
    v, us = np.zeros(2), []
    for k in range(4):
        q, dq = section_reading(tr, k, 0.15)
        r = tr.step_start_readings[k]
        d = 0.0 if k == 0 else height_change_estimate(r.q, stance=r.stance)
        xi = np.concatenate([section_state(q, dq) - xs, v, [d]])
        u = np.clip(K @ (T @ xi), -NU, NU)
        e = c.log[k]
        assert e["k"] == k and e["applied_in_step"] == k + 1
        np.testing.assert_allclose(e["xi"], xi, rtol=0, atol=1e-12)
        np.testing.assert_allclose(e["u"], u, rtol=1e-12, atol=1e-15)
        v = e["u"]
        us.append(v)
    ds = [e["xi"][14] for e in c.log]
    assert max(ds) > 0.015  # the rise was seen
    assert np.all(np.abs(np.array(us[:3])) < NU)  # unsaturated before the rise
    assert np.abs(us[0]).max() > 1e-3
    nominal = c.alpha_nominal
    for k in range(3):  # alphas[j] is step j+1's
        np.testing.assert_array_equal(c.applied[k + 1], us[k])
        expect = nominal.copy()
        expect[list(ROWS)] += control_coefficients(us[k])
        np.testing.assert_array_equal(alphas[k], expect)
        assert alphas[k].shape == (O.N_OUT, N_COEFF)
    ref = _walk(gait, "design", make_controller("rw", gait, model="design"), 4, "step:0.02")
    n0 = int(np.sum(tr.step == 0))
    np.testing.assert_array_equal(tr.q[:n0], ref.q[:n0])
    n1 = n0 + int(np.sum(tr.step == 1))
    assert np.abs(tr.q[n0:n1] - ref.q[n0:n1]).max() > 1e-4


def test_large_gain_saturates_at_nu(gait, x_star):
    xs = x_star("design", 0.15)
    K = np.zeros((2, 15))
    K[0, 5], K[1, 11] = 1e4, -1e4  # on q_T and dq_T: any deviation saturates
    c = make_controller("rw+outer", gait, model="design", gain=_design(K, xs))
    _walk(gait, "design", c, 2)
    assert len(c.log) >= 1  # (an update of nu on both inputs may topple it in step 1)
    np.testing.assert_array_equal(c.applied[1], c.log[0]["u"])
    for e in c.log:
        assert np.all(np.abs(e["u"]) == pytest.approx(NU, rel=0, abs=1e-15))
        np.testing.assert_array_equal(np.sign(e["u"]), np.sign(K @ e["xi"]))


@pytest.mark.parametrize("model", ["design", "detailed"])
@pytest.mark.parametrize("terrain", ["flat", "step:0.05", "step:-0.05"])
def test_height_change_estimate_against_terrain(gait, model, terrain):
    """d(k) from the encoders at the first reading of each step against the terrain's height
    change (landing tread minus the tread left, ``_walked_height_changes``). Measured: detailed
    model within 0.5 mm (the toes' ground penetration); design model +3.4 to +4.1 mm, every
    step, flat or not: the impact sets the old stance leg's spring at rest, which draws that
    toe about 4 mm into its tread (``models.design``, the takeoff tread)."""
    ter = parse_terrain(terrain)
    tr = _walk(gait, model, make_controller("rw", gait, model=model), 5, terrain)
    truth = np.array(_walked_height_changes(tr, ter))
    assert len(truth) >= 3
    if terrain != "flat":
        assert abs(truth).max() == pytest.approx(0.05)  # the step was reached
    est = np.array([height_change_estimate(r.q, stance=r.stance)
                    for r in tr.step_start_readings[1:len(truth) + 1]])
    err = est - truth
    if model == "detailed":
        assert np.abs(err).max() < 1e-3
    else:
        assert np.all((err > 2e-3) & (err < 5e-3))


BAD = [
    ({"K": "__drop__"}, "'K' is missing"),
    ({"K": [[0.0] * 14] * 2}, "'K'"),
    ({"K": [[0.0] * 15]}, "'K'"),
    ({"K": [[0.0] * 4] * 2, "projection": [[0.0] * 15] * 5}, "'projection'"),
    ({"K": [[0.0] * 4] * 2, "projection": [[0.0] * 14] * 4}, "'projection'"),
    ({"K": [["a"] * 15] * 2}, "'K'"),
    ({"nu_rad": None}, "'nu_rad'"),
    ({"nu_rad": -0.1}, "'nu_rad'"),
    ({"nu_rad": "__drop__", "nu_deg": "__drop__"}, "'nu_rad' (or 'nu_deg')"),
    ({"section": "__drop__"}, "'section'"),
    ({"section": {"x_star": [0.0] * 12}}, "'section.delay'"),
    ({"section": {"delay": -0.1, "x_star": [0.0] * 12}}, "'section.delay'"),
    ({"section": {"delay": 0.15}}, "'section.x_star'"),
    ({"section": {"delay": 0.15, "x_star": [0.0] * 11}}, "'section.x_star'"),
    ({"section": {"delay": 0.15, "x_star": [float("nan")] * 12}}, "'section.x_star'"),
]


def _bad(change):
    d = _design(np.zeros((2, 15)), np.zeros(12))
    d.update(change)
    return {k: v for k, v in d.items() if v != "__drop__"}


@pytest.mark.parametrize("change, key", BAD)
def test_bad_designs_are_refused_naming_the_key(change, key):
    with pytest.raises(ValueError, match=key.replace("(", r"\(").replace(")", r"\)")):
        parse_design(_bad(change))


def test_nu_deg_is_read_in_degrees():
    d = _design(np.zeros((2, 15)), np.zeros(12))
    del d["nu_rad"]
    d["nu_deg"] = 5.14
    assert parse_design(d)["nu"] == pytest.approx(NU)


def _cli(args, capsys):
    code = walk_main(args + ["--no-progress"])
    out, err = capsys.readouterr()
    return code, out, err


def test_walk_cli_bad_gain_files_exit_2_with_one_line(capsys, tmp_path):
    cases = [("{not json", "malformed"),
             (json.dumps({"K": [[0.1, 0.2]]}), "'K' must be 2 x r"),
             (json.dumps(_bad({"section": "__drop__"})), "'section'"),
             (json.dumps(_bad({"section": {"delay": 0.15, "x_star": [0.0]}})), "x_star")]
    for i, (text, needle) in enumerate(cases):
        p = tmp_path / f"g{i}.json"
        p.write_text(text)
        code, out, err = _cli(["--controller", "rw+outer", "--gain", str(p)], capsys)
        assert code == 2 and out == ""
        lines = err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], err


def test_missing_default_design_says_how_to_make_it(capsys, monkeypatch, tmp_path, gait):
    monkeypatch.setattr(outer_design, "DEFAULT_DESIGN", tmp_path / "absent.json")
    code, out, err = _cli(["--controller", "rw+outer"], capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "python -m robustwalk.design --nu 5.14 --out robustwalk/data/outer_design.json" in err
    with pytest.raises(outer_design.DesignFileError, match="python -m robustwalk.design"):
        make_controller("rw+outer", gait)
    with pytest.raises(ValueError, match="takes no gain"):
        make_controller("rw", gait, gain={"K": [[0.0]]})


def test_walk_json_reports_the_updates(capsys, tmp_path, x_star):
    """--json: outer_updates has the update in force in each step walked (0 in the first),
    outer_sections the (k, xi, u) of each section, u(k) in force in step k+1."""
    K = np.zeros((2, 15))
    K[0, 0], K[1, 3] = 0.5, -0.5
    p = tmp_path / "g.json"
    p.write_text(json.dumps(_design(K, x_star("design", 0.15))))
    code, out, _ = _cli(["--controller", "rw+outer", "--gain", str(p), "--steps", "3", "--json"],
                        capsys)
    r = json.loads(out)
    assert code == 0 and r["outcome"] == "completed" and r["outer_delay"] == 0.15
    assert len(r["outer_updates"]) == 3 and r["outer_updates"][0] == [0.0, 0.0]
    for s in r["outer_sections"][:2]:
        assert r["outer_updates"][s["k"] + 1] == s["u"]
        assert s["u"] == pytest.approx(np.clip(K @ np.array(s["xi"]), -NU, NU).tolist(), abs=1e-15)
    assert any(abs(x) > 0 for s in r["outer_sections"] for x in s["u"])


def test_delay_zero_reads_the_step_start_and_acts_in_the_same_step(gait):
    """section.delay = 0: the thesis's timing (the rollouts' delay-0 protocol): xi(k) from the
    reading at step k's start, u(k) in force in step k itself; no kernel snapshot."""
    tr0 = _walk(gait, "design", make_controller("rw", gait, model="design"), 2)
    r1 = tr0.step_start_readings[1]
    xs = section_state(r1.q, r1.dq)
    K = np.zeros((2, 15))
    K[0, 6], K[1, 9] = 0.05, -0.05
    c = make_controller("rw+outer", gait, model="design", gain=_design(K, xs, delay=0.0))
    assert c.params[O.K_SNAP_DELAY] == O.SNAP_OFF
    tr = _walk(gait, "design", c, 3)
    assert tr.steps == 3 and [e["k"] for e in c.log] == [1, 2, 3]
    v = np.zeros(2)
    for e in c.log:
        r = tr.step_start_readings[e["k"]]
        xi = np.concatenate([section_state(r.q, r.dq) - xs, v,
                             [height_change_estimate(r.q, stance=r.stance)]])
        np.testing.assert_array_equal(e["xi"], xi)
        assert e["applied_in_step"] == e["k"]
        np.testing.assert_array_equal(c.applied[e["k"]], e["u"])
        v = e["u"]
    np.testing.assert_array_equal(c.applied[0], np.zeros(2))


def test_each_section_subtracts_the_x_star_of_its_own_stance_leg(gait, x_star):
    """The detailed model's orbit is period two, so the design gives x+* per physical stance
    leg; xi(k) must subtract the one of the leg in stance when section k was read (the step
    before the update's), not the one in stance when u(k) is computed."""
    xs = x_star("design", 0.15)
    per_leg = {"left": (xs + 0.01).tolist(), "right": (xs - 0.02).tolist()}
    c = make_controller("rw+outer", gait, model="design",
                        gain=_design(np.zeros((2, 15)), xs) | {"section": {"delay": 0.15,
                                                                            "x_star": per_leg}})
    tr = _walk(gait, "design", c, 4)
    assert len(c.log) >= 3
    for e in c.log:
        q, dq = section_reading(tr, e["k"], 0.15)
        i = int(np.searchsorted(tr.t, tr.step_start_times[e["k"]] + 0.15 - 1e-9))
        leg = "left" if tr.stance[i] == 0 else "right"
        np.testing.assert_allclose(e["xi"][:12] + np.array(per_leg[leg]), section_state(q, dq),
                                   rtol=0, atol=1e-12)
    assert {int(tr.stance[np.searchsorted(tr.t, tr.step_start_times[e["k"]] + 0.15)])
            for e in c.log} == {0, 1}
