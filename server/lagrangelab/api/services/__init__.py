"""What the routes call: the work behind a request, shared by the routes that need it.

A route parses its request (the models of :mod:`..schemas`), calls a function here or in
the engine, and shapes the answer; it imports no other route.

* :mod:`.models`: one compiled model per system (``MODELS``);
* :mod:`.validation`: a request's parameters and vectors checked against its system (422);
* :mod:`.checks`: the gate every answer check passes (who asks, the rate limit, the worker
  time charged, one check at a time) and the exercise a check is about;
* :mod:`.instructor`: the instructor token that opens the instructor's view;
* :mod:`.variants`: each student's variant of an exercise, from the stored seeds;
* the widgets': :mod:`.action` (its formulas), :mod:`.grasp` (the compiled grasps),
  :mod:`.identify` (the identifiable model, its forms, the experiments kept) and
  :mod:`.puma` (the PUMA 560's constants and gravity torques).
"""
