"""Pydantic models of the HTTP API, one module per area: the contract of DESIGN.md, as
OpenAPI shows it at ``/docs`` (the class names are the schema names; ``web/js/api-types.d.ts``
is generated from them).

* :mod:`.common`: the number fields with their ranges (``real``, ``integer``, the state's
  values), ``Params`` / ``Coordinates`` / ``Velocities`` and ``ErrorOut``;
* :mod:`.systems`, :mod:`.dynamics`, :mod:`.sessions`, :mod:`.lessons`, :mod:`.exercises`,
  :mod:`.motion`: the core resources;
* :mod:`.action`, :mod:`.grasp`, :mod:`.identify`, :mod:`.puma`: the lesson widgets.

A schema module imports no route module (an import-linter contract checks it).
"""
