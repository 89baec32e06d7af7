"""Initialisation honours ModelStructure/InitialUnknowns, whatever the connection order."""

import numpy as np
import pytest

import cosim
from cosim.master import Master
from cosim.scenario import find_scenario, load_scenario
from cosim.system import bind

CHAIN = """
name = "holds"
connections = [{conns}]
[experiment]
stop = 0.2
step = 0.1
[components.gain]
fmu = "@Gain@"
parameters = {{ k = 2.0 }}
start = {{ u = 3.0 }}
[components.hold1]
fmu = "@Hold@"
[components.hold2]
fmu = "@Hold@"
"""
LINKS = ['"gain.y -> hold1.u"', '"hold1.y -> hold2.u"']


@pytest.mark.parametrize("links", [LINKS, LINKS[::-1]])
def test_value_read_through_the_initial_state_reaches_the_next_unit(write_scenario, links):
    """hold1.y depends on hold1.u only at initialisation; hold2 must still see 6."""
    system = bind(load_scenario(write_scenario(CHAIN.format(conns=", ".join(links)))))
    r = Master(system).run()
    assert r.ok, r.error
    np.testing.assert_array_equal(r.data["hold2.y"], 6.0)
    assert system.init_passes == 1


def test_paper_results_do_not_depend_on_connection_order():
    sc = load_scenario(find_scenario("paper"))
    a = cosim.simulate(sc, case="nn_q1_still", stop=1.0)
    # the beacon level first: read before the beacon's line of sight is set, unless the
    # init order follows RfBeacon's InitialUnknowns (rf <- los_*)
    sc.connections.sort(key=lambda c: c.src_var != "rf")
    b = cosim.simulate(sc, case="nn_q1_still", stop=1.0)
    assert sc.connections[0].src_var == "rf"
    np.testing.assert_array_equal(a.data.to_numpy(), b.data.to_numpy())
