// The instructor page: asks for the instructor token, keeps it in this tab (sessionStorage),
// and shows the attempts per exercise with a CSV download, each student's variant of the
// exercises with `variants:`, and the buttons that draw new variants (one student, or the
// whole course).
//
// The CSV is fetched with the token in the Authorization header and saved from a blob: a
// `?token=` link would put the token in the browser history and in the server's access log,
// so the server refuses it (400; docs/security.md).

import { ApiError, getAttemptsCsv, getInstructorSummary, postReseed } from "./api.js";
import { el } from "./dom.js";
import { tex } from "./tex.js";

const TOKEN_KEY = "lagrangelab.instructor-token";

const form = /** @type {HTMLFormElement} */ (document.getElementById("token-form"));
const input = /** @type {HTMLInputElement} */ (document.getElementById("token"));
const statusBox = /** @type {HTMLElement} */ (document.getElementById("status"));
const results = /** @type {HTMLElement} */ (document.getElementById("results"));
const rows = /** @type {HTMLElement} */ (document.getElementById("rows"));
const total = /** @type {HTMLElement} */ (document.getElementById("total"));
const csvLink = /** @type {HTMLAnchorElement} */ (document.getElementById("csv"));
const variantRows = /** @type {HTMLElement} */ (document.getElementById("variant-rows"));

/** @returns {string} */
function token() {
  return sessionStorage.getItem(TOKEN_KEY) ?? "";
}

/**
 * @param {string} text
 * @param {"error" | "loading" | ""} [kind]
 */
function say(text, kind = "") {
  statusBox.hidden = !text;
  statusBox.className = `status ${kind}`.trim();
  statusBox.textContent = text;
}

/**
 * What to show for a failed request; a token the server did not accept is forgotten.
 * @param {any} err
 */
function failure(err) {
  if (!(err instanceof ApiError)) return err.message;
  if (err.status !== 401) return err.detail;
  sessionStorage.removeItem(TOKEN_KEY);
  return `Not accepted: ${err.detail}`;
}

/** @param {number} x  a fraction in [0, 1] */
function percent(x) {
  return `${Math.round(x * 100)} %`;
}

/** @typedef {import("./api.js").InstructorSummary["exercises"][number]} ExerciseSummary */

/**
 * A feedback sentence as the student saw it: its `$…$` spans typeset by KaTeX (the
 * checker writes names and factors that way), the rest as plain text — never as HTML.
 * @param {string} text
 */
function feedbackNodes(text) {
  return text.split(/(\$[^$]+\$)/).map((part) =>
    part.length > 2 && part.startsWith("$") && part.endsWith("$")
      ? tex(part.slice(1, -1))
      : document.createTextNode(part),
  );
}

/** @param {ExerciseSummary} s */
function row(s) {
  const feedback = s.common_feedback.length
    ? el(
        "ol",
        {},
        ...s.common_feedback.map((f) =>
          el("li", {}, ...feedbackNodes(f.feedback), document.createTextNode(` (${f.count}×)`)),
        ),
      )
    : el("span", { class: "muted", text: "—" });
  const last = s.last_attempt ? new Date(s.last_attempt).toLocaleString() : "";
  return el(
    "tr",
    {},
    el("td", {}, el("code", { text: s.exercise_id }), el("div", { class: "muted", text: last })),
    el("td", { class: "num", text: String(s.attempts) }),
    el("td", { class: "num", text: String(s.students) }),
    el("td", {
      class: "num",
      text: `${percent(s.success_rate)}`,
      title: `${s.correct} of ${s.attempts} attempts; mean score ${s.mean_score.toFixed(2)}`,
    }),
    el("td", { class: "num", text: String(s.solved_by) }),
    el("td", {}, feedback),
  );
}

/** @typedef {import("./api.js").InstructorSummary["variants"][number]} StudentVariant */

/**
 * Draw new variants for `student` (or, with "", the whole course), then show them.
 * @param {string} student
 */
async function reseed(student) {
  const whom = student ? `student ${student}` : "the whole course";
  if (!window.confirm(`Give ${whom} new numbers in every exercise with variants?`)) return;
  try {
    await postReseed(token(), student ? { student } : {});
    await load();
    say(`New variants drawn for ${whom}.`);
  } catch (err) {
    say(failure(err), "error");
  }
}

/** @param {StudentVariant} v */
function variantRow(v) {
  const numbers = Object.entries(v.variant)
    .map(([name, value]) => `${name} = ${value}`)
    .join(", ");
  const button = el("button", {
    type: "button",
    class: "reseed",
    text: "New variant",
    title: `New numbers for ${v.shown} in every exercise`,
  });
  button.addEventListener("click", () => reseed(v.student));
  return el(
    "tr",
    {},
    el("td", {}, el("code", { text: v.exercise_id })),
    el("td", { text: v.shown }),
    el("td", { class: "variant", text: numbers }),
    el("td", { class: "num", text: String(v.attempts) }),
    el("td", {}, button),
  );
}

async function load() {
  if (!token()) {
    results.hidden = true;
    say("");
    input.focus();
    return;
  }
  say("Loading the attempts…", "loading");
  try {
    const summary = await getInstructorSummary(token());
    rows.replaceChildren(...summary.exercises.map(row));
    if (!summary.exercises.length) {
      rows.append(el("tr", {}, el("td", { colspan: "6", text: "No attempts yet." })));
    }
    variantRows.replaceChildren(...(summary.variants ?? []).map(variantRow));
    if (!summary.variants?.length) {
      variantRows.append(
        el("tr", {}, el("td", { colspan: "5", text: "No attempts at exercises with variants." })),
      );
    }
    const n = summary.exercises.length;
    total.textContent = `${summary.total_attempts} attempts at ${n} exercise${n === 1 ? "" : "s"}`;
    results.hidden = false;
    say("");
  } catch (err) {
    results.hidden = true;
    say(failure(err), "error");
  }
}

async function downloadCsv() {
  say("Preparing the CSV…", "loading");
  try {
    const blob = await getAttemptsCsv(token());
    const url = URL.createObjectURL(blob);
    const link = el("a", { href: url, download: "attempts.csv" });
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 30_000);
    say("");
  } catch (err) {
    say(failure(err), "error");
  }
}

form.addEventListener("submit", (event) => {
  event.preventDefault();
  sessionStorage.setItem(TOKEN_KEY, input.value.trim());
  input.value = "";
  load();
});
document.getElementById("forget")?.addEventListener("click", () => {
  sessionStorage.removeItem(TOKEN_KEY);
  rows.replaceChildren();
  load();
});
document.getElementById("refresh")?.addEventListener("click", () => load());
document.getElementById("reseed-course")?.addEventListener("click", () => reseed(""));
csvLink.addEventListener("click", (event) => {
  event.preventDefault();
  downloadCsv();
});

load();
