"""studies.blind_steps: the sweeps' terrains and the Theta sets the machine walks."""

from __future__ import annotations

import pytest

from robustwalk.controllers.fsm import SCHEDULE_FROM, SCHEDULE_FULL, reflex_thetas
from robustwalk.gait import load_gait
from studies import blind_steps as B


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def test_drops_at_x1_by_default_and_at_positions_on_request():
    (h, x, label, ground), = B.terrains("drops", [0.2], None)
    assert (h, x, label) == (0.2, None, "step:-0.2") and ground.height(1.01) == pytest.approx(-0.2)
    walks = B.terrains("drops", [0.2], (0.79, 0.83, 0.02))
    assert [w[1] for w in walks] == [0.79, 0.81, 0.83]
    assert all(w[3].height(w[1] + 0.01) == pytest.approx(-0.2) for w in walks)
    rises = B.terrains("rises", [0.1], None)
    assert len(rises) == 21 and rises[0][1] == 0.79 and rises[-1][1] == 1.19


@pytest.mark.parametrize("sd,su,rc", [("detailed",) * 3, ("design",) * 3,
                                      ("thesis", "detailed", "design")])
def test_machine_walks_each_set_with_its_own_schedule(gait, sd, su, rc):
    m = B.machine(gait, B.Choice(sd, su, rc))
    assert m.theta_sd == reflex_thetas(sd)["SD"]
    assert (m.numbers["SU"].k_vc, m.numbers["SU"].k_vd, m.numbers["SU"].q_mls_vr) == \
        reflex_thetas(su)["SU"].as_tuple()
    assert m.numbers["RC"].k_vc == reflex_thetas(rc)["RC"].k_vc
    assert (m.sd_design_drop, m.su_design_rise) == (SCHEDULE_FULL[sd]["SD"],
                                                   SCHEDULE_FULL[su]["SU"])
    assert m.sd_schedule_from == SCHEDULE_FROM[sd]
