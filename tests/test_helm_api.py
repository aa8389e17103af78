"""The Helm's own API (issue 23): its parts own their state and are read directly
(``helm.modes.mode``, ``helm.steering.order``, ``helm.estimator.meas``, ``helm.alarms.am``,
...); the Helm keeps only the views no part owns."""
from coursekeeper.helm.loop import Helm


def test_the_helm_forwards_no_part_state():
    props = {n for n, v in vars(Helm).items() if isinstance(v, property)}
    # counts: gathers every part's counters; mode_text: joins modes, heading failure, estimate
    assert props == {"counts", "mode_text"}
    gone = ("mode", "psi_set", "psi_ref", "delta_c", "at_limit", "rudder_limit", "meas",
            "settings", "hs", "am", "mon", "heading_source")
    assert [n for n in gone if hasattr(Helm, n)] == []
