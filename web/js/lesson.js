// The lesson page (/lessons/{slug}): on the left the lesson's text with its math, the
// derivation steps it talks about and its exercises inline; on the right the live column
// of its system (live.js) started with the lesson's parameters and initial state. A
// share link (parameters and state in the query) reopens the same view of the lesson.

import {
  ApiError,
  getDerivation,
  getLesson,
  getSystem,
  lessonPageUrl,
  systemPageUrl,
} from "./api.js";
import { renderSteps } from "./derivation.js";
import { el } from "./dom.js";
import { mountExercise } from "./exercise.js";
import { mountLive } from "./live.js";
import { setLessonHtml } from "./markdown.js";
import {
  lessonProgress,
  noteLessonOpened,
  setStudentName,
  studentId,
  studentName,
} from "./progress.js";
import { readShared } from "./share.js";
import { mountWidgets } from "./widgets/index.js";

const $ = (id) => /** @type {HTMLElement} */ (document.getElementById(id));

/**
 * @typedef {import("./api.js").Lesson} Lesson
 * @typedef {Lesson["next"]} LessonLink
 */

function slugFromPath() {
  const parts = location.pathname.split("/").filter(Boolean);
  return decodeURIComponent(parts[parts.length - 1] || "");
}

/** An error in the page's status box; `more` is extra content (a link, a hint). */
function fail(title, message, ...more) {
  const box = $("page-status");
  box.hidden = false;
  box.className = "status error";
  box.setAttribute("role", "alert");
  box.replaceChildren(
    el("div", {}, el("strong", { text: `${title} ` }), el("span", { text: message }), ...more),
  );
}

function showHeader(lesson) {
  document.title = `${lesson.title} · Lagrange Lab`;
  const chapter = `Chapter ${lesson.chapter} · ${lesson.chapter_title}`;
  $("lesson-crumb").textContent = chapter;
  $("lesson-chapter").textContent = `${chapter} · lesson ${lesson.order}`;
  $("lesson-title").textContent = lesson.title;
  $("lesson-summary").textContent = lesson.summary || "";
  const objectives = $("objectives");
  if (lesson.objectives.length) {
    $("objectives-list").replaceChildren(
      ...lesson.objectives.map((html) => setLessonHtml(el("li"), html)),
    );
    objectives.hidden = false;
  }
}

/**
 * Mount each exercise in its placeholder; one without a placeholder goes at the end.
 * `session()` names the live column's session (its 3D view shows an answer's ghost).
 */
function mountExercises(lesson, onProgress, session) {
  const body = $("lesson-body");
  const extra = $("more-exercises");
  lesson.exercises.forEach((exercise, i) => {
    let box = /** @type {HTMLElement | null} */ (
      body.querySelector(`.exercise[data-exercise="${CSS.escape(exercise.id)}"]`)
    );
    if (!box) {
      box = el("div", { class: "exercise", "data-exercise": exercise.id });
      extra.append(box);
      extra.hidden = false;
    }
    mountExercise(box, exercise, { number: i + 1, onProgress, session });
  });
  // a placeholder naming no exercise of this lesson: say so instead of an empty gap
  for (const node of body.querySelectorAll(".exercise[data-exercise]:not(.exercise-box)")) {
    node.replaceChildren(
      el("p", {
        class: "status error",
        text: `No exercise "${/** @type {HTMLElement} */ (node).dataset.exercise}" in this lesson.`,
      }),
    );
  }
}

function showProgress(slug) {
  const p = lessonProgress(slug);
  const line = $("lesson-progress");
  line.textContent = p.total
    ? `${p.solved} of ${p.total} exercise${p.total === 1 ? "" : "s"} solved`
    : "";
  line.dataset.solved = String(p.solved);
}

function showNav(lesson) {
  const link = (/** @type {LessonLink | null} */ to, rel, label) =>
    to
      ? el(
          "a",
          { href: lessonPageUrl(to.slug), rel, class: `lesson-nav-${rel}` },
          el("span", { class: "lesson-nav-label", text: label }),
          el("span", { class: "lesson-nav-title", text: to.title }),
        )
      : el("span");
  $("lesson-nav").replaceChildren(
    link(lesson.prev, "prev", "← Previous"),
    el("a", { href: "/", class: "lesson-nav-index", text: "All lessons" }),
    link(lesson.next, "next", "Next →"),
  );
}

/** @param {import("./api.js").Exercise} exercise */
const hasVariant = (exercise) => Object.keys(exercise.variant ?? {}).length > 0;

/**
 * The exercises with per-student variants, mounted again with the numbers of whoever
 * answers now (the name field changed): the checks are against their numbers. The
 * sliders stay where they are.
 * @param {string} slug @param {() => void} onProgress
 */
async function remountVariants(slug, onProgress) {
  const fresh = await getLesson(slug, { student: studentId() });
  fresh.exercises.forEach((exercise, i) => {
    if (!hasVariant(exercise)) return;
    const old = document.querySelector(`.exercise[data-exercise="${CSS.escape(exercise.id)}"]`);
    if (!old) return;
    const box = el("div", { class: "exercise", "data-exercise": exercise.id });
    old.replaceWith(box);
    mountExercise(box, exercise, { number: i + 1, onProgress });
  });
}

/**
 * The name field. The exercises with per-student variants follow the name: their numbers
 * belong to who is answering.
 * @param {() => Lesson | undefined} current
 */
function nameField(current) {
  const input = /** @type {HTMLInputElement} */ ($("student-name"));
  input.value = studentName();
  input.addEventListener("change", () => {
    setStudentName(input.value);
    const lesson = current();
    if (lesson?.exercises.some(hasVariant)) {
      remountVariants(lesson.slug, () => showProgress(lesson.slug)).catch((err) =>
        fail("Could not load your numbers.", err.message),
      );
    }
  });
}

/**
 * The system as the live column should see it: the lesson's parameter values as the
 * defaults, so the share link lists only what the student changed and reopens the
 * lesson's own values for the rest.
 */
function lessonSystem(system, lesson) {
  const params = lesson.params || {};
  return {
    ...system,
    parameters: system.parameters.map((p) =>
      p.name in params ? { ...p, default: params[p.name] } : p,
    ),
  };
}

/**
 * The derivation's steps, typeset as soon as they arrive: they are what the student reads
 * first, and never wait for the 3D view (renderSteps gives the thread back between
 * slices, so the view's start-up runs beside it).
 */
async function showDerivation(lesson, derivationP) {
  const box = $("derivation");
  try {
    const derivation = await derivationP;
    await renderSteps(box, derivation, lesson.steps ? { only: lesson.steps } : {});
    $("derivation-link").setAttribute("href", systemPageUrl(lesson.system));
    document.body.dataset.derivation = String(Math.round(performance.now()));
  } catch (err) {
    box.replaceChildren(
      el("p", { class: "status error", text: `Could not load the derivation: ${err.message}` }),
    );
  } finally {
    box.setAttribute("aria-busy", "false");
  }
}

/**
 * The lesson's input: constant values go to the input sliders; a controller (LQR, PD with
 * gravity compensation, …) is set on the session itself.
 * @param {Lesson} lesson
 */
function lessonInput(lesson) {
  const given = lesson.input;
  if (!given || typeof given !== "object") return { values: null, controller: null };
  if (given.type === "constant" && Array.isArray(given.values)) {
    return { values: given.values, controller: null };
  }
  return { values: null, controller: given.type === "none" ? null : given };
}

async function showLive(lesson, derivationP, systemP) {
  const root = $("live");
  let system;
  try {
    system = lessonSystem(await systemP, lesson);
  } catch (err) {
    root.setAttribute("aria-busy", "false");
    root.replaceChildren(
      el("p", { class: "status error", text: `Could not load the system: ${err.message}` }),
    );
    return null;
  }
  // the share link's query wins over the lesson's own values
  const shared = readShared(
    location.search,
    system.parameters,
    system.coordinates.length,
    system.inputs.length,
  );
  const input = lessonInput(lesson);
  const live = await mountLive(root, system, {
    params: { ...(lesson.params || {}), ...shared.params },
    q0: shared.q0 ?? lesson.q0,
    qd0: shared.qd0 ?? lesson.qd0,
    input: shared.input ?? input.values,
    controller: shared.input ? null : input.controller,
    speed: shared.speed,
    derivation: derivationP,
  });
  document.body.dataset.ready = "true";
  return live;
}

async function main() {
  /** @type {Lesson | undefined} */
  let lesson;
  nameField(() => lesson);
  const slug = slugFromPath();
  try {
    lesson = await getLesson(slug, { student: studentId() });
  } catch (err) {
    const back = el("p", {}, el("a", { href: "/", text: "Back to all lessons" }));
    if (err instanceof ApiError && err.status === 404) {
      fail("No such lesson.", `There is no lesson "${slug}".`, back);
    } else if (err instanceof ApiError && err.status === 422) {
      fail("This lesson's file has an error:", "", el("pre", { text: err.detail }), back);
    } else {
      fail("Could not load the lesson.", err.message, back);
    }
    $("lesson").hidden = true;
    $("live").hidden = true;
    document.body.dataset.failed = "true";
    return;
  }
  // the requests first: they run while the lesson's text is typeset
  const systemP = getSystem(lesson.system);
  systemP.catch(() => null); // showLive reports it
  // one request for the derivation: the steps here, the numbers views in the live column
  const derivationP = getDerivation(lesson.system);
  derivationP.catch(() => null); // each user reports its own failure
  showHeader(lesson);
  setLessonHtml($("lesson-body"), lesson.body);
  // a hook for tests and for measuring: when the lesson's equations became visible
  document.body.dataset.equations = String(Math.round(performance.now()));
  noteLessonOpened(slug, lesson.exercises.map((e) => e.id));
  /** @type {import("./live.js").Live | null | undefined} */
  let live = null; // the live column, once it has started (it starts after the exercises)
  mountExercises(
    lesson,
    () => showProgress(slug),
    () => (live?.viewing ? live.session?.id : null), // a ghost needs a 3D view to be in
  );

  showProgress(slug);
  showNav(lesson);
  $("page-status").hidden = true;
  $("lesson").setAttribute("aria-busy", "false");
  document.body.dataset.exercises = String(lesson.exercises.length);

  // the live column first, so its session and 3D view start while the steps are typeset
  const liveP = showLive(lesson, derivationP, systemP);
  liveP.then((shown) => (live = shown)).catch(() => null);
  const derivationShown = showDerivation(lesson, derivationP);
  // interactive parts (the action, identification, …): widgets/index.js imports each;
  // once the 3D view has started (they are further down the lesson than the steps)
  liveP.then((live) => live?.started).then(() => mountWidgets($("lesson-body")));
  await Promise.all([derivationShown, liveP]);
}

main();
