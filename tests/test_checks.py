"""Every built-in ship and autopilot passes the checkers users can run on their own blocks."""
import pytest

from coursekeeper.autopilots.registry import AUTOPILOTS, make_autopilot
from coursekeeper.checks import CheckError, check_autopilot, check_ship_model
from coursekeeper.models import BUILTIN, get_ship

get_ship("fuji")  # loads the optional ships into BUILTIN


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_builtin_ships_pass(name):
    check_ship_model(get_ship(name))


# the closed-loop laws that steer to a set course (none = open loop; kb laws need a built cube)
PILOTS = [a for a in AUTOPILOTS if a not in ("none", "kb", "kb-hybrid")]


# full-state lqr needs the design model's states in the plant: not the 3-DOF (4-DOF) ships
NONLINEAR = ("mariner", "kvlcc2", "container", "esso-osaka")
COMBOS = [(a, s) for a in PILOTS for s in ("fuji", "fuji1") + NONLINEAR
          if not (a == "lqr" and s in NONLINEAR)]


@pytest.mark.parametrize("ap_name,ship_name", COMBOS)
def test_builtin_autopilots_pass(ap_name, ship_name):
    ship = get_ship(ship_name)
    opts = {}
    if ap_name == "state-feedback" and ship.model != "nomoto2":
        opts["W"] = [0.5, 10.0]  # gains on (e, r) for the ships without x3
    if ap_name.startswith("lq") and ship_name in NONLINEAR:
        opts["rho"] = 4.0  # these ships have no speed-loss data: rho must be given
    check_autopilot(make_autopilot(ap_name, ship, opts), ship)


def test_checkers_catch_a_wrong_rudder_sign():
    from coursekeeper.autopilots import StateFeedback
    ship = get_ship("fuji1")
    with pytest.raises(CheckError, match="port"):
        check_autopilot(StateFeedback([-0.5, -0.6]), ship)

    class Backwards(type(ship)):
        def rhs(self, x, delta, env, ops):
            return super().rhs(x, -delta, env, ops)

    b = Backwards("b", ship.K, ship.T, ship.L_m, ship.U0, ship.steering, ship.speed_loss,
                  source="x")
    with pytest.raises(CheckError, match="starboard"):
        check_ship_model(b)
