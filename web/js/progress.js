// What a student did, kept in this browser only (localStorage): the last answer and
// outcome of each exercise, which exercises each lesson has, the optional name sent with
// answers (or else a random anonymous id), and the preferred input mode. An exercise's
// `status` stays "correct" once solved; `last_status` is the outcome of the last try. Storage can be
// full or switched off (private windows): then nothing is remembered, nothing breaks.

const KEYS = {
  exercises: "lagrangelab.exercises.v1",
  lessons: "lagrangelab.lessons.v1",
  name: "lagrangelab.student-name",
  anonymous: "lagrangelab.anonymous-id",
  mode: "lagrangelab.input-mode",
};

/**
 * @typedef {{
 *   status?: "correct" | "incorrect" | "invalid",
 *   score?: number,
 *   last_status?: "correct" | "incorrect" | "invalid",
 *   last_score?: number,
 *   feedback?: string,
 *   feedback_html?: string,
 *   answer?: string,
 *   format?: "text" | "latex",
 *   hints?: number,
 *   solution?: boolean,
 *   at?: string,
 * }} ExerciseProgress
 * @typedef {{opened: boolean, total: number, solved: number, tried: number}} LessonProgress
 */

function read(key) {
  try {
    return localStorage.getItem(key);
  } catch {
    return null;
  }
}

function write(key, value) {
  try {
    if (value === null) localStorage.removeItem(key);
    else localStorage.setItem(key, value);
  } catch {
    // storage full or disabled: progress is a convenience, not a requirement
  }
}

function readJson(key) {
  try {
    const value = JSON.parse(read(key) || "{}");
    return value && typeof value === "object" && !Array.isArray(value) ? value : {};
  } catch {
    return {};
  }
}

/** @param {string} id @returns {ExerciseProgress | null} */
export function exerciseProgress(id) {
  return readJson(KEYS.exercises)[id] || null;
}

/**
 * Merge `patch` into what is stored for exercise `id` (and stamp the time).
 * @param {string} id
 * @param {ExerciseProgress} patch
 * @returns {ExerciseProgress}
 */
export function saveExerciseProgress(id, patch) {
  const all = readJson(KEYS.exercises);
  all[id] = { ...(all[id] || {}), ...patch, at: new Date().toISOString() };
  write(KEYS.exercises, JSON.stringify(all));
  return all[id];
}

/** Remember that lesson `slug` was opened and which exercises it holds (for the index). */
export function noteLessonOpened(slug, exerciseIds) {
  const all = readJson(KEYS.lessons);
  all[slug] = { exercises: exerciseIds, opened: new Date().toISOString() };
  write(KEYS.lessons, JSON.stringify(all));
}

/**
 * @param {string} slug
 * @param {string[] | null} [known] the lesson's exercise ids from the server
 * @returns {LessonProgress}
 */
export function lessonProgress(slug, known = null) {
  const lesson = readJson(KEYS.lessons)[slug];
  if (!lesson && !known) return { opened: false, total: 0, solved: 0, tried: 0 };
  const exercises = readJson(KEYS.exercises);
  // the ids the server lists (GET /api/lessons) count even before the lesson is opened
  const ids = known ?? (Array.isArray(lesson?.exercises) ? lesson.exercises : []);
  const records = ids.map((id) => exercises[id]).filter(Boolean);
  return {
    opened: Boolean(lesson),
    total: ids.length,
    solved: records.filter((r) => r.status === "correct").length,
    tried: records.filter((r) => r.status).length,
  };
}

/** The name the student typed (may be ""). */
export function studentName() {
  return (read(KEYS.name) || "").trim();
}

/** @param {string} name */
export function setStudentName(name) {
  write(KEYS.name, name.trim() ? name.trim().slice(0, 80) : null);
}

/** Who sends an answer: the student's name, or else a random id made once per browser. */
export function studentId() {
  const name = studentName();
  if (name) return name;
  let id = read(KEYS.anonymous);
  if (!id) {
    // getRandomValues, not randomUUID: a course server on plain http is no secure context
    const bytes = crypto.getRandomValues(new Uint8Array(8));
    id = `anon-${Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("")}`;
    write(KEYS.anonymous, id);
  }
  return id;
}

/** "text" (plain input, the default) or "math" (the MathLive editor, an opt-in), as the
 * student last chose. */
export function inputMode() {
  return read(KEYS.mode) === "math" ? "math" : "text";
}

/** @param {"math" | "text"} mode */
export function setInputMode(mode) {
  write(KEYS.mode, mode);
}
