"""A course: every lesson under a folder, re-read when a file changes, and its checks.

:class:`Course` keeps a broken lesson listed with its error while the others work; it
builds a lesson on first use (deriving its system, disk-cached) and again when its file or
its YAML system changes. :meth:`Course.check` is ``lagrangelab lessons check``.

>>> course = Course(LESSONS)
>>> "planar-elbow" in [s["slug"] for s in course.summaries()]
True
"""

from __future__ import annotations

import re
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..mechanics import derive
from ..mechanics.cache import cache_path
from ..mechanics.results import Derivation
from ..mechanics.spec import SystemSpec
from ..systems import UnknownSystem, load_system
from ..systems.yaml_loader import (
    LESSONS,
    ContentError,
    find_system_files,
    lessons_root,
    load_system_yaml,
    relative,
    yaml_id,
)
from . import mathcheck
from .exercise import Exercise
from .front_matter import check_front_matter, slug_of
from .lesson import Lesson, build_lesson
from .lesson_checks import Reported, math_spans_of, motion_problems, state_problems
from .source import LessonSource, read_source

__all__ = ["LESSONS", "Course", "UnknownExercise", "UnknownLesson"]


class UnknownLesson(KeyError):
    def __str__(self) -> str:
        return f"no lesson {self.args[0]!r}"


class UnknownExercise(KeyError):
    def __str__(self) -> str:
        return f"no exercise {self.args[0]!r}"


def _default_spec_of(system_id: str) -> SystemSpec:
    try:
        return load_system(system_id)
    except UnknownSystem as exc:
        raise KeyError(system_id) from exc


def _default_derive(spec: SystemSpec) -> Derivation:
    return derive(spec)


class Course:
    """All lessons under ``root``, re-read when a file changes; a broken one keeps its error.

    ``summaries()`` is cheap (front matter only); ``lesson(slug)`` and ``exercise(id)``
    build the lesson on first use (deriving its system, disk-cached) — call them from a
    worker thread.
    """

    def __init__(
        self,
        root: Path | str | None = None,
        *,
        spec_of: Callable[[str], SystemSpec] = _default_spec_of,
        derive_fn: Callable[[SystemSpec], Derivation] = _default_derive,
    ):
        self.root = Path(root) if root is not None else lessons_root()
        self.derive_fn = derive_fn
        self._spec_of = spec_of
        self._lock = threading.RLock()  # guards the dicts below, held only briefly
        # one lock per lesson file for building it: a lesson being built (its system
        # derived, its math typeset) keeps no other lesson, list or check waiting
        self._build_locks: dict[Path, threading.Lock] = {}
        self._sources: dict[Path, tuple[tuple[int, int], LessonSource | ContentError]] = {}
        # path → ((mtime, the system's spec it was built with), lesson or its error)
        self._built: dict[Path, tuple[tuple[tuple[int, int], Any], Lesson | ContentError]] = {}
        # the course's own YAML systems: path → ((mtime_ns, size), spec or its error)
        self._systems: dict[Path, tuple[tuple[int, int], SystemSpec | ContentError]] = {}

    def files(self) -> list[Path]:
        """The lesson files: ``root`` itself if it is a file, else every ``*.md`` under it
        (except READMEs)."""
        if self.root.is_file():
            return [self.root]
        if not self.root.is_dir():
            return []
        return sorted(p for p in self.root.rglob("*.md") if p.name.lower() != "readme.md")

    def system_files(self) -> list[Path]:
        """The YAML system files under the course folder (``lessons check`` validates them)."""
        folder = self.root.parent if self.root.is_file() else self.root
        return find_system_files(folder) if folder.is_dir() else []

    def spec_of(self, system_id: str) -> SystemSpec:
        """A system by id: built-in, under the default lessons folder, or in this course."""
        try:
            return self._spec_of(system_id)
        except KeyError:
            for f in self.system_files():
                if yaml_id(f) == system_id:
                    return self._system(f)
            raise

    def _system(self, path: Path) -> SystemSpec:
        """A YAML system file of this course, validated and derived (a system the engine
        cannot derive is a ContentError at its line), read again when it changes."""
        st = path.stat()
        stamp = (st.st_mtime_ns, st.st_size)
        with self._lock:
            hit = self._systems.get(path)
        if hit is None or hit[0] != stamp:
            try:
                spec: SystemSpec | ContentError = load_system_yaml(path, derivable=True)
            except ContentError as exc:
                spec = exc
            hit = (stamp, spec)
            with self._lock:
                self._systems[path] = hit
        if isinstance(hit[1], ContentError):
            raise hit[1]
        return hit[1]

    def _source(self, path: Path) -> LessonSource | ContentError:
        st = path.stat()
        mtime = (st.st_mtime_ns, st.st_size)  # a save within one clock tick changes the size
        hit = self._sources.get(path)
        if hit is None or hit[0] != mtime:
            try:
                src: LessonSource | ContentError = read_source(path)
            except ContentError as exc:
                src = exc
            hit = (mtime, src)
            self._sources[path] = hit
            self._built.pop(path, None)
        return hit[1]

    def index(self) -> list[tuple[Path, LessonSource | ContentError, str | None]]:
        """Every file with its source (or error) and slug, duplicates marked broken."""
        out = []
        seen_slugs: dict[str, Path] = {}
        seen_ids: dict[str, tuple[Path, int]] = {}
        with self._lock:
            for path in self.files():
                src = self._source(path)
                slug = None
                if isinstance(src, LessonSource):
                    try:
                        slug = slug_of(path, src.meta)
                        check_front_matter(path, src.meta, self.spec_of)
                        if slug in seen_slugs:
                            raise ContentError(
                                path,
                                1,
                                f"slug {slug!r} is also used by "
                                f"{relative(seen_slugs[slug], self.root)}",
                            )
                        for eid, line in src.exercise_ids:
                            if eid in seen_ids:
                                other, oline = seen_ids[eid]
                                raise ContentError(
                                    path,
                                    line,
                                    f"exercise id {eid!r} is also used in "
                                    f"{relative(other, self.root)}:{oline}",
                                )
                        seen_slugs[slug] = path
                        seen_ids.update({eid: (path, line) for eid, line in src.exercise_ids})
                    except ContentError as exc:
                        src = exc
                        slug = slug or re.sub(r"^\d+[-_]", "", path.stem)
                else:
                    slug = re.sub(r"^\d+[-_]", "", path.stem)
                out.append((path, src, slug))
        return out

    def summaries(self) -> list[dict[str, Any]]:
        """``[{slug, title, chapter, chapter_title, order, system, summary, exercises,
        broken}]`` in course order (``exercises``: the ids); ``broken`` is ``None`` or the
        error ``file:line: message``."""
        rows = []
        for path, src, slug in self.index():
            meta = src.meta if isinstance(src, LessonSource) else {}
            if isinstance(src, LessonSource) and self._cheap(src):
                # a broken body is listed broken, before anyone opens it (unless somebody
                # is building it right now: the list does not wait for that)
                self._build(path, src, wait=False)
            built = self._built.get(path)
            broken = src if isinstance(src, ContentError) else None
            if broken is None and built is not None and isinstance(built[1], ContentError):
                broken = built[1]
            rows.append(
                {
                    "slug": slug,
                    "title": str(meta.get("title") or path.stem),
                    "chapter": meta.get("chapter") if isinstance(meta.get("chapter"), int) else 999,
                    "chapter_title": str(meta.get("chapter_title") or ""),
                    "order": meta.get("order") if isinstance(meta.get("order"), int) else 999,
                    "system": str(meta.get("system") or ""),
                    "summary": str(meta.get("summary") or ""),
                    "exercises": [e for e, _ in src.exercise_ids]
                    if isinstance(src, LessonSource)
                    else [],
                    "broken": str(broken) if broken is not None else None,
                }
            )
        rows.sort(key=lambda r: (r["chapter"], r["order"], r["slug"]))
        titles: dict[int, str] = {}
        for r in rows:  # a chapter's title may be given by any of its lessons
            if r["chapter_title"]:
                titles.setdefault(r["chapter"], r["chapter_title"])
        for r in rows:
            r["chapter_title"] = titles.get(r["chapter"], f"Chapter {r['chapter']}")
        return rows

    def lesson(self, slug: str) -> Lesson:
        """The built lesson ``slug``; ``UnknownLesson`` or the lesson's ``ContentError``."""
        for path, src, s in self.index():
            if s != slug:
                continue
            if isinstance(src, ContentError):
                raise src
            built = self._build(path, src)
            if isinstance(built, ContentError):
                raise built
            assert built is not None  # it waited for the build
            return built
        raise UnknownLesson(slug)

    def _build(
        self, path: Path, src: LessonSource, *, wait: bool = True
    ) -> Lesson | ContentError | None:
        """The built lesson of ``path`` (or its error), built again when the file changed
        or its system did (a YAML system's spec is a new object after an edit). With
        ``wait`` false, None instead of waiting for another thread's build of it."""
        try:
            spec: SystemSpec | None = self.spec_of(str(src.meta.get("system")))
        except (ContentError, KeyError):
            spec = None  # build_lesson names the mistake
        with self._lock:
            mtime = self._sources[path][0]
            hit = self._built.get(path)
            build_lock = self._build_locks.setdefault(path, threading.Lock())
        if hit is not None and hit[0][0] == mtime and hit[0][1] is spec:
            return hit[1]
        if not build_lock.acquire(blocking=wait):
            return None
        try:  # a second caller waits for the first one's build instead of starting one
            with self._lock:
                hit = self._built.get(path)
            if hit is None or hit[0][0] != mtime or hit[0][1] is not spec:
                try:
                    built: Lesson | ContentError = build_lesson(src, self.spec_of, self.derive_fn)
                except ContentError as exc:
                    built = exc
                hit = ((mtime, spec), built)
                with self._lock:
                    if self._sources.get(path, (None,))[0] == mtime:  # not edited meanwhile
                        self._built[path] = hit
        finally:
            build_lock.release()
        return hit[1]

    def _cheap(self, src: LessonSource) -> bool:
        """Whether building this lesson needs no long derivation: its system's is on
        disk already (a course's own YAML systems are derived when they are read; the
        built-in ones by the server's warm-up), or the course derives by its own
        function (tests). Such lessons are built when the course is listed."""
        if self.derive_fn is not _default_derive:
            return True
        try:
            return cache_path(self.spec_of(str(src.meta.get("system")))).exists()
        except (ContentError, KeyError, ValueError, OSError):
            return False  # the front matter check names this mistake

    def exercise(self, exercise_id: str) -> Exercise:
        """The exercise ``exercise_id`` of whichever lesson declares it."""
        for _path, src, slug in self.index():
            if isinstance(src, LessonSource) and any(e == exercise_id for e, _ in src.exercise_ids):
                lesson = self.lesson(slug)
                return next(e for e in lesson.exercises if e.id == exercise_id)
        raise UnknownExercise(exercise_id)

    def sources_ok(self) -> list[LessonSource]:
        """The lessons that parse (the broken files left out)."""
        return [src for _p, src, _s in self.index() if isinstance(src, LessonSource)]

    def neighbours(self, slug: str) -> tuple[dict | None, dict | None]:
        rows = [r for r in self.summaries() if r["broken"] is None or r["slug"] == slug]
        slugs = [r["slug"] for r in rows]
        if slug not in slugs:
            return None, None
        k = slugs.index(slug)
        pick = lambda r: {"slug": r["slug"], "title": r["title"]}  # noqa: E731
        return (
            pick(rows[k - 1]) if k > 0 else None,
            pick(rows[k + 1]) if k + 1 < len(rows) else None,
        )

    def check(
        self,
        progress: Callable[[str], None] | None = None,
        *,
        warn: Callable[[str], None] | None = None,
        on_error: Callable[[str], None] | None = None,
        math: bool = True,
    ) -> tuple[int, list[str]]:
        """Validate and derive every YAML system, build every lesson, run every
        exercise's test answers and render every math span with KaTeX (``math``):
        ``(number of files, errors as file:line: message)``, files relative to the
        course folder. ``warn`` hears what could not be checked (no node for KaTeX);
        ``on_error`` hears each error as it is found (after the ``progress`` of its file)."""
        errors = Reported(on_error)
        count = 0
        root = self.root
        spans: list[mathcheck.MathSpan] = []
        for f in self.system_files():
            count += 1
            if progress is not None:
                progress(f"system: {relative(f, root)}")
            try:
                self._system(f)
            except ContentError as exc:
                errors.append(exc.relative_to(root))
        for path, src, slug in self.index():
            count += 1
            if progress is not None:
                progress(slug)
            if isinstance(src, ContentError):
                errors.append(src.relative_to(root))
                continue
            try:
                lesson = self.lesson(slug)
            except ContentError as exc:
                errors.append(exc.relative_to(root))
                continue
            for ex in lesson.exercises:
                errors.extend(ex.run_tests(root))
            spec = self.spec_of(lesson.meta["system"])
            errors.extend(motion_problems(lesson, spec, root))
            read = self._sources[path][1]
            raw = read.meta if isinstance(read, LessonSource) else {}
            errors.extend(state_problems(lesson, raw, self.derive_fn(spec), root))
            spans.extend(math_spans_of(path, lesson, root))
        if math:
            if progress is not None:
                progress(f"math: {len(spans)} formulas rendered with KaTeX")
            found, warning = mathcheck.render_errors(spans)
            errors.extend(found)
            if warning is not None and warn is not None:
                warn(warning)
        return count, list(errors)
