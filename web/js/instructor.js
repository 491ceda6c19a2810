// The instructor page: asks for the instructor token, keeps it in this tab (sessionStorage),
// and shows the attempts per exercise with a CSV download.
//
// The CSV is fetched with the token in the Authorization header and saved from a blob: a
// `?token=` link would put the token in the browser history and in the server's access log,
// so the server refuses it (400; docs/security.md).

import { el } from "./dom.js";
import { tex } from "./tex.js";

const SUMMARY_URL = "/api/instructor/summary";
const CSV_URL = "/api/instructor/attempts.csv";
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
 * Fetch `url` with the token; throws an Error with the server's sentence on a failure.
 * @param {string} url
 */
async function authorized(url) {
  const response = await fetch(url, { headers: { Authorization: `Bearer ${token()}` } });
  if (response.ok) return response;
  let detail = response.statusText;
  try {
    const body = await response.json();
    if (typeof body.detail === "string") detail = body.detail;
  } catch {
    // not JSON: keep the status text
  }
  if (response.status === 401) sessionStorage.removeItem(TOKEN_KEY);
  throw new Error(response.status === 401 ? `Not accepted: ${detail}` : detail);
}

/** @param {number} x  a fraction in [0, 1] */
function percent(x) {
  return `${Math.round(x * 100)} %`;
}

/**
 * @typedef {{feedback: string, count: number}} FeedbackCount
 * @typedef {{exercise_id: string, attempts: number, students: number, correct: number,
 *   success_rate: number, mean_score: number, solved_by: number,
 *   last_attempt: string | null, common_feedback: FeedbackCount[]}} ExerciseSummary
 */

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
    const response = await authorized(SUMMARY_URL);
    /** @type {{total_attempts: number, exercises: ExerciseSummary[]}} */
    const summary = await response.json();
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
    say(err.message, "error");
  }
}

async function downloadCsv() {
  say("Preparing the CSV…", "loading");
  try {
    const blob = await (await authorized(CSV_URL)).blob();
    const url = URL.createObjectURL(blob);
    const link = el("a", { href: url, download: "attempts.csv" });
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 30_000);
    say("");
  } catch (err) {
    say(err.message, "error");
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
