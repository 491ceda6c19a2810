"""The server's warm-up never keeps a student waiting (issue 14: checks within 300 ms also
in the first minute): a lesson being built blocks no other lesson, list or check; the
warm-up goes in course order; what the disk cache misses is derived by a child process;
the requests in flight are counted so that the warm-up can yield to them."""

from __future__ import annotations

import asyncio
import threading
from types import SimpleNamespace

import pytest

import lagrangelab as ll
from lagrangelab.api.services import warmup
from lagrangelab.content.course import Course
from lagrangelab.mechanics.cache import cache_path

LESSON = """\
---
title: {title}
chapter: 1
order: {order}
summary: One line.
objectives: [Read it.]
system: {system}
---
Text.

```{{exercise}}
id: {slug}-t
prompt: What is $T$?
answer: derivation.kinetic_energy
tests:
  - {{answer: "0", outcome: incorrect}}
```
"""


def write_course(tmp_path, lessons):
    for order, (slug, system) in enumerate(lessons, 1):
        text = LESSON.format(title=slug, order=order, system=system, slug=slug)
        (tmp_path / f"{order:02d}-{slug}.md").write_text(text, encoding="utf-8")
    return tmp_path


def test_a_lesson_being_built_keeps_no_other_lesson_or_list_waiting(tmp_path):
    write_course(tmp_path, [("slow", "cartpole"), ("quick", "inverted_pendulum")])
    release, entered = threading.Event(), threading.Event()

    def derive_fn(spec):
        if spec.id == "cartpole":  # this build hangs until the test lets it go
            entered.set()
            assert release.wait(60)
        return ll.derive(spec)

    course = Course(tmp_path, derive_fn=derive_fn)
    slow = threading.Thread(target=course.lesson, args=("slow",))
    slow.start()
    try:
        assert entered.wait(60)
        done = threading.Event()
        rows: list = []

        def other() -> None:
            rows.extend(course.summaries())
            course.lesson("quick")
            course.exercise("quick-t")
            done.set()

        threading.Thread(target=other, daemon=True).start()
        # with one lock for the whole course this waited for the slow build (forever here)
        assert done.wait(60), "the quick lesson waited for the slow one's build"
        assert [r["slug"] for r in rows] == ["slow", "quick"]
    finally:
        release.set()
        slow.join(60)
    assert course.lesson("slow").exercises[0].id == "slow-t"


def test_two_callers_of_one_lesson_share_one_build(tmp_path):
    write_course(tmp_path, [("one", "inverted_pendulum")])
    calls = []
    gate = threading.Event()

    def derive_fn(spec):
        calls.append(spec.id)
        assert gate.wait(60)
        return ll.derive(spec)

    course = Course(tmp_path, derive_fn=derive_fn)
    out: list = []
    threads = [threading.Thread(target=lambda: out.append(course.lesson("one"))) for _ in range(3)]
    for t in threads:
        t.start()
    gate.set()
    for t in threads:
        t.join(60)
    assert len(out) == 3 and out[0] is out[1] is out[2]
    assert calls.count("inverted_pendulum") == 1


def test_the_plan_is_the_course_order_each_lesson_after_its_system(tmp_path):
    write_course(tmp_path, [("b", "cartpole"), ("a", "inverted_pendulum"), ("c", "cartpole")])

    app = SimpleNamespace(state=SimpleNamespace(course=Course(tmp_path)))
    specs = [ll.load_system(i) for i in ("planar_elbow", "inverted_pendulum", "cartpole")]
    specs.append(ll.load_system("falling_mass"))
    steps = warmup._course_order(app, specs)
    assert [(s.id, slug) for s, slug in steps] == [
        ("cartpole", "b"),
        ("inverted_pendulum", "a"),
        ("cartpole", "c"),
        ("falling_mass", None),  # the systems no lesson uses, smallest first
        ("planar_elbow", None),
    ]


def test_what_the_disk_cache_misses_is_derived_by_a_child_process(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    spec = ll.load_system("falling_mass")
    assert not cache_path(spec).exists()
    child = warmup.prederive([spec, spec])
    assert child.proc is not None and child.pending == {"falling_mass"}
    child.wait_for("falling_mass", threading.Event())
    assert child.pending == set()
    child.close()
    assert child.proc.returncode == 0
    assert cache_path(spec).exists()  # the server's process now only loads it
    again = warmup.prederive([spec])
    assert again.proc is None  # nothing missing: no child
    assert warmup.prederive([spec], cache=False).proc is None


def test_requests_in_flight_are_counted_but_not_websockets_or_event_streams():
    counter = warmup.InFlight()
    seen = []

    async def app(scope, receive, send):
        seen.append((scope["type"], counter._busy))

    mw = warmup.CountRequests(app, counter)
    asyncio.run(mw({"type": "http", "headers": []}, None, None))
    asyncio.run(mw({"type": "websocket", "headers": []}, None, None))
    stream = {"type": "http", "headers": [(b"accept", b"text/event-stream")]}
    asyncio.run(mw(stream, None, None))
    assert seen == [("http", 1), ("websocket", 0), ("http", 0)]
    assert counter._busy == 0 and counter.wait(quiet=0.0, longest=0.0)


def test_a_busy_server_delays_the_warm_up_but_never_stops_it():
    counter = warmup.InFlight()
    counter.enter()
    assert counter.wait(quiet=0.0, longest=0.05) is False  # busy: it went on after `longest`
    woke = []
    t = threading.Thread(target=lambda: woke.append(counter.wait(quiet=0.0, longest=60)))
    t.start()
    counter.leave()  # the request ends: the waiting warm-up goes on at once
    t.join(60)
    assert woke == [True]


@pytest.mark.parametrize("busy", [0, 1])
def test_in_flight_wait_needs_the_quiet_moment(busy):
    counter = warmup.InFlight()
    for _ in range(busy):
        counter.enter()
    assert counter.wait(quiet=0.0, longest=0.0) is (busy == 0)
