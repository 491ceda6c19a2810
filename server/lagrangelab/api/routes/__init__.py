"""One module per resource: ``systems``, ``dynamics``, ``sessions``, ``lessons``,
``exercises``, ``motion``, ``devreload`` and the widgets' ``action``, ``grasp``, ``identify``
and ``puma``. Each parses its requests, calls a service (:mod:`..services`) or the engine,
and shapes the answer; none imports another."""
