"""Lessons as plain files: Markdown with YAML front matter, exercises as fenced blocks.

A lesson file ``lessons/<chapter folder>/NN-name.md`` reads::

    ---
    title: The planar elbow manipulator
    chapter: 3
    chapter_title: Robot arms
    order: 2
    summary: D(q), the Christoffel symbols and C for the two-link arm.
    objectives: [Read D(q) off the kinetic energy, …]
    system: planar_elbow          # a built-in id or a YAML system under lessons/
    params: {m2: 1.5}             # initial slider values (checked against the ranges)
    q0: [0.5, 0.3]
    steps: [kinetic_energy, matrix_form, christoffel, coriolis]   # default: all
    ---
    Text with $inline$ and $$display$$ math.

    ```{exercise}
    id: elbow-d11
    prompt: What is $d_{11}$?
    answer: derivation.mass_matrix[0][0]
    tests:
      - {answer: "m1 lc1^2 + …", outcome: correct}
    ```

Directives (fenced blocks): ``{exercise}``, ``{compare}`` (a formula as the text prints it
against the engine's, with the verdict computed here), ``{derived}`` (an engine result
shown in place: ``derivation.mass_matrix``, or ``D(q) := derivation.mass_matrix`` with a
LaTeX label), ``{widget}`` (an interactive widget of :data:`~.source.WIDGETS`), ``{try}`` and
``{note}`` (callouts). Every expression goes through the
safe parser; ``derivation.<result>[i][j]`` names a result of the engine (0-based), so an
expected answer can never drift from what the engine derives. Mistakes raise
:class:`~lagrangelab.systems.yaml_loader.ContentError` with ``file:line``; :class:`~.course.Course`
keeps a broken lesson listed with its error while the others work. See ``docs/authoring.md``.

The modules, in the order a lesson goes through them:

- :mod:`.source`: reading a file (front matter, directive blocks, line numbers);
- :mod:`.front_matter`: the front matter checked against its system;
- :mod:`.expressions`: the system's symbols and ``derivation.…`` references, parsed;
- :mod:`.exercise`, :mod:`.exercise_options`: an ``{exercise}`` block and its options;
- :mod:`.compare`: a ``{compare}`` block and its verdict;
- :mod:`.lesson`: the lesson built, every directive rendered (:mod:`.markdown`);
- :mod:`.course`: all lessons of a folder, rebuilt when a file changes, and
  ``lessons check``; :mod:`.watch` (which files changed), :mod:`.mathcheck` (KaTeX).
"""
