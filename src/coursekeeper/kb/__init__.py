"""Borkowski's adaptive knowledge-base course keeping.

* :mod:`.model` — internal yaw models ``r' = f(r) + b delta`` (Norrbin, RBF), fitting, on-line
  identifier;
* :mod:`.tables` — the tables R, Psi, Delta (§2.1) from a model or a log, interpolation;
* :mod:`.region` — the Region cube (§2.2) by backward reachability, save/load, checks;
* :mod:`.controller` — the decision rule with K, J, K* (§2.3);
* :mod:`.fl` — feedback-linearising adaptive autopilot with RBF approximator (§2.4);
* :mod:`.switching` — the switching rule between the two (§2.4);
* :mod:`.autopilots` — the :class:`~coursekeeper.autopilots.base.Autopilot` classes;
* :mod:`.trial` — the KB's model of a ship from a simulated sea trial (runs the engine);
* :mod:`.factories` — the registry factories ``make_kb``, ``make_fl_adaptive``,
  ``make_kb_hybrid``.
"""
