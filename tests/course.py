"""The app's own course (``$LAGRANGELAB_LESSONS`` or the repository's ``lessons/``), built
once per test process.

Several test modules parametrize over its lessons and exercises at collection time; one
:class:`~lagrangelab.content.course.Course` shared by all of them reads, resolves and
renders each lesson once per xdist worker instead of once per module. Tests only read it:
a test that changes a course builds its own (``Course(tmp_path)``).
"""

from __future__ import annotations

from lagrangelab.content.course import Course

COURSE = Course()
