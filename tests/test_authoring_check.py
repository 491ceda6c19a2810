"""The stricter ``lagrangelab lessons check`` and an edit loop without restarts.

Each test writes a small course to a temporary folder: a lesson, a YAML system, a
mistake; then checks what the command, the course listing and the API say about it.
"""

from __future__ import annotations

import os
import shutil
import textwrap

import pytest
from fastapi.testclient import TestClient

from lagrangelab import systems
from lagrangelab.app import Settings, create_app
from lagrangelab.cli import main
from lagrangelab.content import mathcheck
from lagrangelab.content.course import Course
from lagrangelab.systems.yaml_loader import ContentError

LESSON = """\
---
title: A lesson
chapter: 1
order: 1
summary: One line.
objectives: [Know $m$.]
system: {system}
---
{body}

```{{exercise}}
id: ex-one
prompt: What is $m$?
answer: m
tests:
  - {{answer: "m", outcome: correct}}
```
"""

SYSTEM = """\
id: slider
title: A slider
coordinates:
  - {name: x, unit: m}
parameters:
  - {name: m, default: 1, min: 0.1, max: 2, positive: true}
  - {name: k, default: 1, min: 0.1, max: 5, positive: true}
kinetic: '1/2 m x_dot^2'
potential: '1/2 k x^2'
"""

NOT_QUADRATIC = SYSTEM.replace("kinetic: '1/2 m x_dot^2'", "kinetic: 'm x_dot^4'")


def write(folder, name, text):
    f = folder / name
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(textwrap.dedent(text), encoding="utf-8")
    return f


def bump(f, text):
    """Rewrite ``f`` so that its mtime surely changes (filesystems with 1 s stamps)."""
    st = f.stat()
    f.write_text(text, encoding="utf-8")
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))


@pytest.fixture
def course_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_LESSONS", str(tmp_path))
    return tmp_path


def test_an_exercise_id_used_twice_in_one_file_is_an_error(tmp_path):
    body = LESSON.format(system="falling_mass", body="Text.")
    twice = body + body[body.index("```{exercise}") :]
    write(tmp_path, "01-a.md", twice)
    count, errors = Course(tmp_path).check(math=False)
    assert len(errors) == 1
    assert (
        "01-a.md:18: exercise id 'ex-one' is used twice in this file (first at line 11)"
        in (errors[0])
    )


@pytest.mark.skipif(
    shutil.which("node") is None or not (mathcheck.KATEX / "package.json").is_file(),
    reason="KaTeX runs in node",
)
def test_math_katex_cannot_render_is_an_error_with_its_line(tmp_path):
    body = "Fine $x^2$.\n\nBroken $\\frac{1}{2$ and\n$\\thetta_1$.\n\n$$\\dot q$$"
    write(tmp_path, "01-a.md", LESSON.format(system="falling_mass", body=body))
    _count, errors = Course(tmp_path).check()
    assert len(errors) == 2, errors
    assert errors[0].startswith("01-a.md:11: math $\\frac{1}{2$ does not render")
    assert errors[1].startswith("01-a.md:12: math $\\thetta_1$ does not render")
    assert "Undefined control sequence" in errors[1]


def test_without_node_the_math_check_is_skipped_with_a_warning(tmp_path, monkeypatch):
    write(tmp_path, "01-a.md", LESSON.format(system="falling_mass", body="$\\oops$"))
    monkeypatch.setattr(mathcheck.shutil, "which", lambda name: None)
    warnings = []
    _count, errors = Course(tmp_path).check(warn=warnings.append)
    assert errors == []
    assert warnings == ["math not checked: node is not installed (KaTeX runs in node)"]


def test_a_broken_body_is_listed_broken_before_anyone_opens_it(tmp_path):
    body = "```{derived}\nderivation.mass_matrix[3][0]\n```"
    write(tmp_path, "01-a.md", LESSON.format(system="falling_mass", body=body))
    course = Course(tmp_path, derive_fn=lambda spec: __import__("lagrangelab").derive(spec))
    (row,) = course.summaries()
    assert row["broken"] is not None and "out of range" in row["broken"]


def test_yaml_indentation_errors_get_one_line_of_advice(tmp_path):
    bad = LESSON.format(system="falling_mass", body="Text.").replace("tests:", "  tests:")
    write(tmp_path, "01-a.md", bad)
    _count, errors = Course(tmp_path).check(math=False)
    assert len(errors) == 1
    assert "not valid YAML" in errors[0] and "check the indentation" in errors[0]


def test_paths_are_relative_to_the_course_and_output_is_in_order(course_dir, capsys):
    write(course_dir, "ch1/01-a.md", LESSON.format(system="falling_mass", body="Text."))
    bad = LESSON.format(system="falling_mass", body="Text.").replace("order: 1", "order: 2")
    bad = bad.replace("ex-one", "ex-two").replace('"m", outcome', '"2 m", outcome')
    write(course_dir, "ch2/02-b.md", bad)
    assert main(["lessons", "check", str(course_dir)]) == 1
    lines = capsys.readouterr().out.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.endswith("] b"))
    assert lines[k].startswith("[2/2]")
    assert lines[k + 1].startswith("  ch2/02-b.md:") and "test answer '2 m'" in lines[k + 1]
    assert lines[-1].endswith("1 error")


def test_a_system_the_engine_cannot_derive_is_reported_and_answers_422(course_dir):
    write(course_dir, "systems/slider.yaml", NOT_QUADRATIC)
    write(course_dir, "01-a.md", LESSON.format(system="slider", body="Text."))
    _count, errors = Course(course_dir).check(math=False)
    assert errors and errors[0].startswith("systems/slider.yaml:8: the engine cannot derive")
    assert "not quadratic" in errors[0]
    client = TestClient(create_app(Settings(warm=False)))
    for url in ("/api/systems/slider", "/api/systems/slider/derivation"):
        r = client.get(url)
        assert r.status_code == 422, (url, r.status_code, r.text)
        assert "slider.yaml:8" in r.json()["detail"]


def test_a_changed_system_file_is_read_again_and_a_new_one_found(course_dir):
    f = write(course_dir, "slider.yaml", SYSTEM)
    first = systems.load_system("slider")
    assert systems.load_system("slider") is first  # unchanged: the same spec
    bump(f, SYSTEM.replace("title: A slider", "title: A spring slider"))
    again = systems.load_system("slider")
    assert again.title == "A spring slider"
    write(course_dir, "other.yaml", SYSTEM.replace("id: slider", "id: other_slider"))
    assert "other_slider" in systems.content_systems()
    assert systems.load_system("other_slider").id == "other_slider"


def test_derive_finds_a_course_system_with_lessons(tmp_path, capsys, monkeypatch):
    # recorded, so that what `derive --lessons` sets in os.environ is undone after the test
    monkeypatch.setenv("LAGRANGELAB_LESSONS", "")
    monkeypatch.delenv("LAGRANGELAB_LESSONS")
    write(tmp_path, "slider.yaml", SYSTEM)
    assert main(["derive", "slider"]) == 2
    assert "LAGRANGELAB_LESSONS" in capsys.readouterr().err
    assert main(["derive", "--lessons", str(tmp_path), "slider"]) == 0
    assert "A slider (slider)" in capsys.readouterr().out


def test_derive_names_a_system_mistake_without_a_traceback(tmp_path, capsys, monkeypatch):
    # recorded, so that what `derive --lessons` sets in os.environ is undone after the test
    monkeypatch.setenv("LAGRANGELAB_LESSONS", "")
    monkeypatch.delenv("LAGRANGELAB_LESSONS")
    write(tmp_path, "slider.yaml", NOT_QUADRATIC)
    assert main(["derive", "--lessons", str(tmp_path), "slider"]) == 2
    assert "slider.yaml:8: the engine cannot derive" in capsys.readouterr().err


def test_content_errors_know_their_relative_path(tmp_path):
    exc = ContentError(tmp_path / "ch1" / "01-a.md", 3, "oops")
    assert exc.relative_to(tmp_path) == "ch1/01-a.md:3: oops"


CAMERA = SYSTEM + "camera: {position: [0, -3, 1], look_at: [0, 0, 0.5], fov: 40}\n"


def test_a_declared_camera_is_carried_to_the_scene(tmp_path):
    from lagrangelab.mechanics import derive
    from lagrangelab.scenes.description import describe
    from lagrangelab.systems.yaml_loader import load_system_yaml

    spec = load_system_yaml(write(tmp_path, "slider.yaml", CAMERA))
    assert spec.camera is not None
    assert (spec.camera.position, spec.camera.look_at, spec.camera.fov) == (
        (0.0, -3.0, 1.0),
        (0.0, 0.0, 0.5),
        40.0,
    )
    assert describe(derive(spec)).camera == spec.camera
    plain = load_system_yaml(write(tmp_path, "plain.yaml", SYSTEM))
    assert plain.camera is None and describe(derive(plain)).camera is None


@pytest.mark.parametrize(
    ("camera", "message"),
    [
        ("camera: [0, 1, 2]", "'camera' is {position"),
        ("camera: {look_at: [0, 0, 0]}", "camera.position is required"),
        ("camera: {position: [0, 1]}", "camera.position is a list of 3 numbers"),
        ("camera: {position: [0, 1, 'a']}", "camera.position is a list of 3 numbers"),
        ("camera: {position: [0, 0, 0]}", "are the same point"),
        ("camera: {position: [0, 1, 2], fov: 200}", "camera.fov is an angle in degrees"),
        ("camera: {position: [0, 1, 2], zoom: 2}", "unknown camera key 'zoom'"),
    ],
)
def test_a_bad_camera_names_its_line(tmp_path, camera, message):
    from lagrangelab.systems.yaml_loader import load_system_yaml

    with pytest.raises(ContentError) as err:
        load_system_yaml(write(tmp_path, "slider.yaml", SYSTEM + camera + "\n"))
    assert message in str(err.value)
    assert err.value.line == 10


def test_a_course_folder_is_checked_with_its_own_systems_as_the_server_serves_it(
    course_dir, capsys
):
    # a new instructor's trial: `lessons check COURSE` said ok for `system: bead_on_hoop`
    # (a YAML system of the repository's lessons/ folder), and the server started with
    # LAGRANGELAB_LESSONS=COURSE listed the lesson as broken: unknown system
    write(course_dir, "01-a.md", LESSON.format(system="bead_on_hoop", body="Text."))
    before = os.environ.get("LAGRANGELAB_LESSONS")
    assert main(["lessons", "check", str(course_dir)]) == 1
    assert "unknown system 'bead_on_hoop'" in capsys.readouterr().out
    assert os.environ.get("LAGRANGELAB_LESSONS") == before  # main() leaves it as it was
    # the built-in (Python) systems are found whatever the folder
    write(course_dir, "01-a.md", LESSON.format(system="falling_mass", body="Text."))
    assert main(["lessons", "check", str(course_dir)]) == 0
