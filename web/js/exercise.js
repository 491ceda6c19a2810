// The inline exercise widget: the prompt, an answer box, the "we read your answer as …"
// line while typing (POST …/interpret, rendered with KaTeX), "Check" (POST …/check) with
// the feedback and score, hints one at a time, the solution, and the last answer and
// outcome kept in this browser (progress.js).
//
// The answer box is plain text by default, as STACK's is: what the prompts suggest
// (`r_dot^2`, `m2 g lc2 cos(q1 + q2)`) is read exactly as typed, and the preview under
// it shows how. A math editor (MathLive) turns that same typing into other LaTeX — a
// space leaves a parenthesis, `_` takes the rest of a name into a subscript —, so it is
// an opt-in ("math editor"), remembered in this browser. A parse error is pointed at in
// the text the student typed (quoted, marked, selected on Check), never at a column of
// LaTeX they never saw.
//
// MathLive is ~850 kB: it is imported only when a student turns the math editor on (and
// then on the first focus of a later page); if it cannot load, the box stays plain text
// and says so.

import { ApiError, checkAnswer, interpretAnswer } from "./api.js";
import { el } from "./dom.js";
import { setLessonHtml } from "./markdown.js";
import { mountMotion } from "./motion.js";
import {
  exerciseProgress,
  inputMode,
  saveExerciseProgress,
  setInputMode,
  studentId,
} from "./progress.js";
import { tex } from "./tex.js";

// "we read your answer as …" follows the typing this long after the last key
const PREVIEW_MS = 300;

/**
 * @typedef {import("./api.js").Exercise} Exercise
 * @typedef {import("./api.js").CheckReply} CheckReply
 */

const TEXT_EXAMPLES = {
  expression: "as text: + - * / ^ ( ) sin cos sqrt …",
  equation: "as text, with = between the two sides",
  vector: "a vector as text: [a, b]",
  matrix: "a matrix as text: [[a, b], [c, d]] or [a, b; c, d]",
};

// MathLive writes vectors and matrices as \begin{bmatrix}…; the parser reads [a, b] in
// plain text, so those answers start in plain text.
const TEXT_FIRST = new Set(["vector", "matrix"]);

/** @type {Promise<typeof import("mathlive")> | null} */
let mathLive = null;

/** Import MathLive once (the import map maps "mathlive" to /vendor/mathlive/…). */
function loadMathLive() {
  if (!mathLive) {
    mathLive = import("mathlive").then((module) => {
      // its fonts and sounds from our own server, never a CDN: the app works offline
      module.MathfieldElement.fontsDirectory = "/vendor/mathlive/fonts";
      module.MathfieldElement.soundsDirectory = "/vendor/mathlive/sounds";
      return module;
    });
    mathLive.catch(() => null); // callers handle the failure; keep the console clean
  }
  return mathLive;
}

/** An id fragment safe in an HTML id and a CSS selector. */
function slugId(id) {
  return id.replace(/[^A-Za-z0-9_-]/g, "-");
}

const STATUS_TEXT = {
  correct: "Solved",
  incorrect: "Tried",
  invalid: "Tried",
  none: "Not tried yet",
};

/**
 * Fill the placeholder `box` (`<div class="exercise" data-exercise="ID">`) with the widget.
 * @param {HTMLElement} box
 * @param {Exercise} exercise
 * @param {{number: number, onProgress?: () => void, session?: () => string | null | undefined}} options
 *   `session`: the page's live session, whose 3D view shows an answer's motion as a ghost
 */
export function mountExercise(box, exercise, { number, onProgress, session }) {
  const base = `ex-${slugId(exercise.id)}`;
  const saved = exerciseProgress(exercise.id) || {};
  const titleId = `${base}-title`;
  const inputId = `${base}-answer`;

  const status = el("span", { class: "ex-status", id: `${base}-status` });
  /** The badge: the last try's outcome, and that it was solved before if a later try
   * is wrong ("✓ Solved" beside "Not quite." would say two things at once). */
  const showStatus = (/** @type {string} */ kind, score = 1, earlier = false) => {
    const shown = earlier && kind !== "correct" ? "solved-earlier" : kind;
    status.dataset.status = shown;
    status.textContent =
      shown === "solved-earlier"
        ? "Solved earlier"
        : kind === "incorrect" && score > 0
          ? `Partly right (${Math.round(score * 100)} %)`
          : STATUS_TEXT[kind] || STATUS_TEXT.none;
    box.dataset.status = kind === "correct" || earlier ? "correct" : kind;
  };
  // the last try (saved beside the sticky "solved"), or the outcome itself for old records
  const lastTry = {
    status: saved.last_status || saved.status,
    score: saved.last_score ?? saved.score,
  };
  showStatus(lastTry.status || "none", lastTry.score, saved.status === "correct");

  const prompt = setLessonHtml(el("div", { class: "ex-prompt" }), exercise.prompt);

  // every symbol the answer may use, with how to type it (closed: the list can be long)
  const symbols = exercise.symbols.length
    ? el(
        "details",
        { class: "ex-symbols" },
        el("summary", { text: "Symbols you can use, and how to type them" }),
        el(
          "div",
          { class: "ex-symbol-list" },
          ...exercise.symbols.map((s) =>
            el("span", { class: "ex-symbol" }, tex(s.latex), el("code", { text: s.name })),
          ),
        ),
      )
    : null;

  // --- the answer box ----------------------------------------------------------------
  /** @type {"math" | "text"} */
  let mode = TEXT_FIRST.has(exercise.answer_type) ? "text" : inputMode();
  /** @type {HTMLInputElement} */
  const textBox = /** @type {HTMLInputElement} */ (
    el("input", {
      type: "text",
      id: inputId,
      class: "ex-text",
      autocomplete: "off",
      autocapitalize: "off",
      spellcheck: "false",
      "aria-describedby": `${base}-preview ${base}-status`,
    })
  );
  /** @type {import("mathlive").MathfieldElement | null} */
  let mathField = null;
  // a LaTeX answer restored from storage waits here until the math field exists
  let pendingLatex = saved.format === "latex" && mode === "math" ? saved.answer || "" : "";
  // (a LaTeX answer shown as text still reads: the parser knows the LaTeX subset)
  if (saved.answer && !pendingLatex) textBox.value = saved.answer;

  // An <input> cannot style part of its text: a copy of the text behind it, transparent
  // but for a parse error's span, draws the wavy underline in place (scrolled with it).
  const underlay = el("div", { class: "ex-underlay", "aria-hidden": "true" });
  const fieldSlot = el("div", { class: "ex-field" }, underlay, textBox);
  // checked: the math editor (MathLive) instead of the plain-text box
  const mathToggle = /** @type {HTMLInputElement} */ (
    el("input", { type: "checkbox", id: `${base}-math`, class: "ex-math-toggle" })
  );
  const modeNote = el("span", { class: "ex-mode-note muted", role: "status" });
  const label = el("label", { for: inputId, class: "ex-label", text: "Your answer" });

  /** The answer as the server should read it. */
  const current = () =>
    mode === "math" && mathField
      ? { answer: mathField.value, format: /** @type {const} */ ("latex") }
      : { answer: textBox.value, format: /** @type {const} */ ("text") };

  /** Last successful interpretation (its LaTeX seeds the math field on a switch). */
  let lastLatex = "";

  async function useMathField({ focus = false } = {}) {
    let module;
    try {
      module = await loadMathLive();
    } catch {
      mode = "text";
      mathToggle.checked = false;
      mathToggle.disabled = true;
      showPlaceholder();
      modeNote.textContent = "The math editor could not load: type your answer as text.";
      return;
    }
    if (mode !== "math") return; // switched back while loading
    if (!mathField) {
      mathField = new module.MathfieldElement();
      mathField.id = inputId;
      mathField.classList.add("ex-math");
      mathField.setAttribute("aria-describedby", `${base}-preview ${base}-status`);
      mathField.addEventListener("input", (event) => {
        // Enter in a math field is an input event of type insertLineBreak
        if (/** @type {InputEvent} */ (event).inputType === "insertLineBreak") check();
        else schedulePreview();
      });
      mathField.addEventListener("keydown", (event) => {
        if (event.key === "Enter" && !event.shiftKey) {
          event.preventDefault();
          check();
        }
      });
    }
    const seed = pendingLatex || (textBox.value.trim() ? lastLatex || textBox.value : "");
    pendingLatex = "";
    const field = mathField;
    fieldSlot.replaceChildren(field);
    if (seed) field.value = seed;
    if (focus) {
      // a field just connected may not take focus until MathLive has mounted it
      field.focus();
      if (document.activeElement !== field) {
        field.addEventListener("mount", () => field.focus(), { once: true });
        requestAnimationFrame(() => {
          if (document.activeElement !== field) field.focus();
        });
      }
    }
    box.dataset.mode = "math";
  }

  function useTextBox() {
    if (mathField && fieldSlot.contains(mathField)) {
      // the field's LaTeX as it is: the parser reads its LaTeX subset in either mode
      // (MathLive's ASCII-math, l_(c2) and all, it would not)
      if (mathField.value) textBox.value = mathField.value;
      fieldSlot.replaceChildren(underlay, textBox);
    }
    box.dataset.mode = "text";
  }

  // the placeholder says what happens: a math editor opens, or how to type plain text
  const showPlaceholder = () => {
    textBox.placeholder =
      mode === "math"
        ? "type your answer (a math editor opens)"
        : TEXT_EXAMPLES[exercise.answer_type] || TEXT_EXAMPLES.expression;
  };
  showPlaceholder();
  mathToggle.checked = mode === "math";
  box.dataset.mode = "text"; // until MathLive is up, the box is plain text either way
  mathToggle.addEventListener("change", () => {
    mode = mathToggle.checked ? "math" : "text";
    setInputMode(mode);
    clearMark();
    showPlaceholder();
    if (mode === "text") {
      useTextBox();
      textBox.focus();
    } else {
      useMathField({ focus: true });
    }
    schedulePreview();
  });
  textBox.addEventListener("focus", () => {
    // the first focus in math mode loads MathLive; an empty box becomes a math field
    // (one with text typed meanwhile stays text, so no keystroke is lost)
    if (mode !== "math" || mathField) return;
    loadMathLive()
      .then(() => {
        if (mode !== "math" || textBox.value.trim()) {
          if (mode === "math") {
            mode = "text";
            mathToggle.checked = false;
            showPlaceholder();
          }
          return;
        }
        useMathField({ focus: document.activeElement === textBox });
      })
      .catch(() => useMathField());
  });
  textBox.addEventListener("input", () => {
    clearMark();
    schedulePreview();
  });
  textBox.addEventListener("keydown", (event) => {
    if (event.key === "Enter") {
      event.preventDefault();
      check();
    }
  });

  // --- "we read your answer as …" ----------------------------------------------------
  const preview = el("p", { class: "ex-preview", id: `${base}-preview`, "aria-live": "polite" });
  let previewTimer = 0;
  let previewSeq = 0;
  /** @type {AbortController | null} */
  let previewAbort = null;

  function schedulePreview() {
    clearTimeout(previewTimer);
    previewTimer = window.setTimeout(runPreview, PREVIEW_MS);
  }

  /** "We read your answer as …": the server's reading, typeset as a textbook would (a
   * fraction full size, not squeezed into the line). */
  function showReading(latex, lead = "We read your answer as ") {
    clearMark();
    preview.dataset.state = "ok";
    preview.replaceChildren(
      el("span", { class: "muted", text: lead }),
      tex(`\\displaystyle ${latex}`),
    );
  }

  async function runPreview() {
    const { answer, format } = current();
    const seq = ++previewSeq;
    previewAbort?.abort();
    if (!answer.trim()) {
      preview.replaceChildren();
      preview.dataset.state = "empty";
      return;
    }
    previewAbort = new AbortController();
    let reply;
    try {
      reply = await interpretAnswer(
        exercise.id,
        { answer, format, student: studentId() },
        { signal: previewAbort.signal },
      );
    } catch (err) {
      if (err.name === "AbortError" || seq !== previewSeq) return;
      if (err.status === 429) {
        // the server reads one preview per browser at a time and the one we aborted may
        // still be running there: ask again shortly, still for the newest text
        previewTimer = window.setTimeout(runPreview, PREVIEW_MS);
        return;
      }
      preview.dataset.state = "unavailable";
      preview.replaceChildren(
        el("span", { class: "muted", text: `(no preview: ${err.detail || err.message})` }),
      );
      return;
    }
    if (seq !== previewSeq) return;
    if (reply.ok) {
      lastLatex = reply.latex;
      showReading(reply.latex);
    } else {
      showParseError(reply.error || "", reply.column ?? null, answer, format);
    }
  }

  /**
   * A parse error, said at the place in what the student typed: the server's sentence
   * with its "at column N" as "at ‘…’" (the typed text there), the answer below with the
   * place marked, and the field's mark. In the math editor the column counts characters
   * of LaTeX the student never saw: the place is left out.
   * @param {string} message
   * @param {number | null} column
   * @param {string} answer
   * @param {"text" | "latex"} format
   * @returns {string} the sentence
   */
  function showParseError(message, column, answer, format) {
    const place = format === "text" ? errorPlace(message, column, answer) : null;
    const sentence = sayWhere(message, place, answer);
    preview.dataset.state = "error";
    preview.replaceChildren(el("span", { class: "ex-parse-error", text: sentence }));
    if (place) {
      preview.append(pointAt(answer, place));
      markField(place);
    }
    return sentence;
  }

  // --- the mark in the plain-text field (the underlay) -----------------------------------
  /** @type {{start: number, end: number} | null} */
  let marked = null;

  /** @param {{start: number, end: number}} place */
  function markField(place) {
    marked = place;
    const chars = Array.from(textBox.value);
    underlay.replaceChildren(
      chars.slice(0, place.start).join(""),
      el("mark", { text: chars.slice(place.start, place.end).join("") || " " }),
      chars.slice(place.end).join(""),
    );
    syncUnderlay();
    fieldSlot.classList.add("has-mark");
  }

  function clearMark() {
    // called on every keystroke: touch the DOM only when there is a mark to clear (a
    // needless change makes the next read of the box's scroll lay out the whole page)
    if (!marked) return;
    marked = null;
    underlay.replaceChildren();
    fieldSlot.classList.remove("has-mark");
  }

  function syncUnderlay() {
    if (!marked) return; // the underlay only draws a mark
    underlay.style.transform = `translateX(${-textBox.scrollLeft}px)`;
  }
  textBox.addEventListener("scroll", syncUnderlay);
  textBox.addEventListener("keyup", syncUnderlay);

  /** Select the marked span in the field (after Check: typing replaces just that part). */
  function selectMark() {
    if (!marked || mode !== "text" || !fieldSlot.contains(textBox)) return;
    const { start, end } = utf16Range(textBox.value, marked);
    textBox.focus();
    textBox.setSelectionRange(start, Math.max(end, start));
    syncUnderlay();
  }

  // --- check and feedback --------------------------------------------------------------
  const checkButton = el("button", { type: "button", class: "primary ex-check", text: "Check" });
  const feedback = el("div", {
    class: "ex-feedback",
    id: `${base}-feedback`,
    role: "status",
    "aria-live": "polite",
  });
  let checking = false;
  // "See your answer move", offered after a check on a model-piece exercise (motion.js)
  const motion = mountMotion(exercise, { base, session });

  /** @param {CheckReply | {status: string, score?: number, feedback?: string, feedback_html?: string}} reply */
  function showFeedback(reply, { restored = false } = {}) {
    const kind = reply.status;
    const score = reply.score ?? 0;
    const head =
      kind === "correct"
        ? "Correct."
        : kind === "invalid"
          ? "Not readable."
          : score > 0
            ? "Partly right."
            : "Not quite.";
    feedback.dataset.status = kind;
    // the server's sentence, unless it only repeats the verdict ("Correct.")
    const text = reply.feedback && reply.feedback !== head ? reply.feedback : "";
    // the server's HTML of it (its $…$ math, an instructor's Markdown) when it sent one
    const sentence = !text
      ? null
      : reply.feedback_html
        ? setLessonHtml(el("span", { class: "ex-feedback-text" }), reply.feedback_html)
        : el("span", { class: "ex-feedback-text", text });
    const parts = [
      el("strong", { class: "ex-verdict", text: head }),
      kind === "invalid" ? null : el("span", { class: "ex-score", text: ` Score ${fmtScore(score)}.` }),
      sentence ? " " : null,
      sentence,
      restored ? el("span", { class: "muted", text: " (your last check)" }) : null,
    ];
    feedback.replaceChildren(...parts.filter((part) => part !== null));
  }

  async function check() {
    if (checking) return;
    const { answer, format } = current();
    if (!answer.trim()) {
      feedback.dataset.status = "empty";
      feedback.replaceChildren("Type an answer first.");
      return;
    }
    checking = true;
    checkButton.setAttribute("aria-busy", "true");
    checkButton.setAttribute("disabled", "");
    feedback.dataset.status = "checking";
    feedback.replaceChildren(el("span", { class: "muted", text: "Checking…" }));
    try {
      const reply = await checkAnswer(exercise.id, { answer, format, student: studentId() });
      if (reply.status === "invalid" && reply.diagnosis === "parse") {
        // the parse error at the place in what they typed, in the feedback and the field
        // (a check's reply has no column: errorPlace reads it from the sentence)
        const sentence = showParseError(reply.feedback, null, answer, format);
        reply.feedback = sentence;
        reply.feedback_html = "";
        showFeedback(reply);
        selectMark();
      } else {
        showFeedback(reply);
      }
      if (reply.interpreted_latex) showReading(reply.interpreted_latex);
      if (reply.status !== "invalid") {
        motion.offer(answer, format, { wrong: reply.status === "incorrect" });
      }
      const before = exerciseProgress(exercise.id)?.status;
      // a correct answer stays solved in the progress even if a later try is wrong; the
      // last try's own outcome is kept beside it, for the badge and the restored feedback
      const earlier = before === "correct";
      const status = earlier && reply.status !== "correct" ? "correct" : reply.status;
      saveExerciseProgress(exercise.id, {
        status,
        score: status === "correct" ? 1 : reply.score,
        last_status: reply.status,
        last_score: reply.score,
        feedback: reply.feedback,
        feedback_html: reply.feedback_html,
        answer,
        format,
      });
      showStatus(reply.status, reply.score, earlier);
      if (reply.status === "correct") showSolution(true);
      onProgress?.();
    } catch (err) {
      feedback.dataset.status = "error";
      const detail = err instanceof ApiError ? err.detail : err.message;
      feedback.replaceChildren(
        el(
          "strong",
          { text: err.status === 429 ? "Too many checks at once. " : "Could not check. " },
        ),
        `${detail}${err.status === 429 ? " Wait a moment, then try again." : ""}`,
      );
    } finally {
      checking = false;
      checkButton.removeAttribute("aria-busy");
      checkButton.removeAttribute("disabled");
    }
  }
  checkButton.addEventListener("click", () => check());

  // --- hints ---------------------------------------------------------------------------
  const hintList = el("ol", { class: "ex-hints", id: `${base}-hints`, "aria-live": "polite" });
  const hintButton = el("button", {
    type: "button",
    class: "ex-hint",
    "aria-controls": `${base}-hints`,
  });
  let hintsShown = 0;
  function showHints(n) {
    while (hintsShown < Math.min(n, exercise.hints.length)) {
      hintList.append(
        setLessonHtml(el("li", { class: "ex-hint-text" }), exercise.hints[hintsShown]),
      );
      hintsShown += 1;
    }
    const left = exercise.hints.length - hintsShown;
    hintButton.textContent = left
      ? hintsShown
        ? `Another hint (${left} left)`
        : `Hint (${left})`
      : "No more hints";
    if (!left) hintButton.setAttribute("disabled", "");
  }
  showHints(saved.hints || 0);
  hintButton.addEventListener("click", () => {
    showHints(hintsShown + 1);
    saveExerciseProgress(exercise.id, { hints: hintsShown });
  });

  // --- solution ------------------------------------------------------------------------
  const solution = el("div", { class: "ex-solution", id: `${base}-solution`, hidden: "" });
  const solutionButton = el("button", {
    type: "button",
    class: "ex-show-solution",
    "aria-controls": `${base}-solution`,
    "aria-expanded": "false",
    text: "Show solution",
  });
  let solutionRendered = false;
  function showSolution(open) {
    if (open && !solutionRendered) {
      solution.append(el("h4", { text: "Solution" }));
      solution.append(setLessonHtml(el("div"), exercise.solution));
      solutionRendered = true;
    }
    solution.hidden = !open;
    solutionButton.setAttribute("aria-expanded", String(open));
    solutionButton.textContent = open ? "Hide solution" : "Show solution";
  }
  solutionButton.addEventListener("click", () => {
    const open = solution.hidden;
    showSolution(open);
    if (open) saveExerciseProgress(exercise.id, { solution: true });
  });
  if (saved.status === "correct") showSolution(false);

  // --- layout ----------------------------------------------------------------------------
  box.classList.add("exercise-box");
  box.setAttribute("role", "group");
  box.setAttribute("aria-labelledby", titleId);
  const parts = [
    el(
      "header",
      { class: "ex-head" },
      el("h3", { id: titleId, text: `Exercise ${number}` }),
      status,
    ),
    prompt,
    symbols,
    el(
      "div",
      { class: "ex-answer" },
      label,
      fieldSlot,
      el(
        "span",
        { class: "ex-mode" },
        mathToggle,
        el("label", { for: `${base}-math`, text: "math editor" }),
      ),
    ),
    modeNote,
    preview,
    el(
      "div",
      { class: "ex-actions" },
      checkButton,
      exercise.hints.length ? hintButton : null,
      exercise.solution ? solutionButton : null,
    ),
    feedback,
    motion.root,
    hintList,
    solution,
  ];
  box.replaceChildren(...parts.filter((part) => part !== null));

  if (saved.status) {
    // the last try's verdict with its own sentence (not the sticky "solved" of an earlier one)
    const last = { ...saved, status: lastTry.status, score: lastTry.score };
    showFeedback(/** @type {any} */ (last), { restored: true });
  }
  if (saved.answer) {
    // restore "we read your answer as …" for the restored answer
    const { answer, format } = { answer: saved.answer, format: saved.format || "text" };
    interpretAnswer(exercise.id, { answer, format, student: studentId() })
      .then((reply) => {
        if (reply.ok && preview.dataset.state !== "ok") {
          lastLatex = reply.latex;
          showReading(reply.latex, "Your last answer, read as ");
        }
      })
      .catch(() => null);
  }
  return { check };
}

/** A score for display: 1 → "1", 0.5 → "0.5". */
function fmtScore(score) {
  return String(Math.round(score * 100) / 100);
}

// the parser's "at column N" (1-based, in characters of the text it read)
const AT_COLUMN = / at column (\d+)/;
// what a token of the parser is, from its first character (exercises/parser.py, _TOKEN)
const TOKEN =
  /^(?:[A-Za-z\u0370-\u03ff][\u0307\u0308]*(?:[A-Za-z0-9\u0307\u0308]|_(?=[A-Za-z0-9]))*'*|\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+|\\[A-Za-z]+|\*\*)/u;

/**
 * Where in `answer` a parse error is: `{start, end}` in characters (code points), from the
 * reply's column or else the message's "at column N"; the span covers the token there.
 * @param {string} message
 * @param {number | null} column
 * @param {string} answer
 * @returns {{start: number, end: number} | null}
 */
function errorPlace(message, column, answer) {
  const col = column ?? Number(AT_COLUMN.exec(message)?.[1] ?? NaN);
  if (!Number.isFinite(col) || col < 1) return null;
  const chars = Array.from(answer);
  const start = Math.min(chars.length, col - 1);
  if (start >= chars.length) return { start: chars.length, end: chars.length };
  const token = TOKEN.exec(chars.slice(start).join(""));
  return { start, end: start + (token ? Array.from(token[0]).length : 1) };
}

/**
 * The server's sentence with its column said as the typed text there: "at ‘r0)^^2’", or
 * "at the end, after ‘…’". Without a place the column is only dropped.
 * @param {string} message
 * @param {{start: number, end: number} | null} place
 * @param {string} answer
 */
function sayWhere(message, place, answer) {
  if (!AT_COLUMN.test(message) && !place) return message;
  const chars = Array.from(answer);
  let where = "";
  if (place && place.start >= chars.length) {
    const tail = chars.slice(-12).join("").trim();
    const quoted = `‘${chars.length > 12 ? "…" : ""}${tail}’`;
    // "… but found the end" already says where: only what it comes after
    if (tail) where = `${/the end\b/.test(message) ? "," : " at the end,"} after ${quoted}`;
  } else if (place) {
    // the token and a little on each side, so that the place can be found by eye
    const from = Math.max(0, place.start - 6);
    const to = Math.min(chars.length, place.end + 6);
    const snippet = chars.slice(from, to).join("");
    where = ` at ‘${from > 0 ? "…" : ""}${snippet}${to < chars.length ? "…" : ""}’`;
  }
  return AT_COLUMN.test(message)
    ? message.replace(AT_COLUMN, where)
    : message.replace(/(;|$)/, `${where}$1`);
}

/**
 * `place` (code points) as a range of UTF-16 units, for setSelectionRange.
 * @param {string} text
 * @param {{start: number, end: number}} place
 */
function utf16Range(text, { start, end }) {
  const chars = Array.from(text);
  const units = (/** @type {number} */ n) => chars.slice(0, n).join("").length;
  return { start: units(start), end: units(end) };
}

/**
 * The answer with the span of `place` marked.
 * @param {string} answer
 * @param {{start: number, end: number}} place
 */
function pointAt(answer, { start, end }) {
  const chars = Array.from(answer);
  return el(
    "code",
    { class: "ex-point", "aria-hidden": "true" },
    chars.slice(0, start).join(""),
    el("mark", { text: chars.slice(start, end).join("") || " " }),
    chars.slice(end).join(""),
  );
}
