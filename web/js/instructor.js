// The instructor page: asks for the instructor token, keeps it in this tab (sessionStorage),
// and shows the attempts per exercise with a CSV download.
//
// The CSV is fetched with the token in the Authorization header and saved from a blob: a
// `?token=` link would put the token in the browser history and in the server's access log,
// so the server refuses it (400; docs/security.md).

import { ApiError, getAttemptsCsv, getInstructorSummary } from "./api.js";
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
csvLink.addEventListener("click", (event) => {
  event.preventDefault();
  downloadCsv();
});

load();
