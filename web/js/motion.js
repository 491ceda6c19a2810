// "See your answer move": after a check of an exercise whose answer is a piece of a model
// (an equation of motion, q̈, an entry of D or g, T, V, …), the model the answer implies is
// simulated on the server beside the true one (POST /api/exercises/{id}/motion) and shown
// here: q(t) of both overlaid, the true energy T + V along both motions, and the sentences
// that read the difference ("… it falls up: the sign of the gravity term is flipped").
// A button opens it (keyboard: Enter or Space); the charts follow the column's width, so
// it reads on a phone too.

import uPlot from "uplot";
import { ApiError, postMotion } from "./api.js";
import { el } from "./dom.js";
import { setLessonHtml } from "./markdown.js";

const HEIGHT = 170;
const TRUE_COLORS = ["#3b4fd8", "#2f9e44", "#ae3ec9", "#1098ad", "#495057", "#f08c00"];
const ANSWER_COLOR = "#d8573b";

/**
 * @typedef {import("./api.js").MotionReply} MotionReply
 * @typedef {MotionReply["diagnoses"][number]} Diagnosis
 */

/**
 * The motion widget of one exercise: hidden until `offer` is called after a check.
 * @param {{id: string, motion?: boolean}} exercise
 * @param {{base: string}} options  `base` prefixes the element ids
 */
export function mountMotion(exercise, { base }) {
  const panelId = `${base}-motion`;
  const button = el("button", {
    type: "button",
    class: "ex-motion-show",
    "aria-expanded": "false",
    "aria-controls": panelId,
    text: "See your answer move",
  });
  const status = el("p", { class: "ex-motion-status", role: "status", "aria-live": "polite" });
  const diagnoses = el("ul", { class: "ex-motion-diagnoses" });
  const qBox = el("figure", { class: "plot ex-motion-q" });
  const eBox = el("figure", { class: "plot ex-motion-energy" });
  const legend = el(
    "p",
    { class: "ex-motion-legend muted" },
    el("span", { class: "ex-motion-key true", text: "— true model" }),
    " ",
    el("span", { class: "ex-motion-key answer", text: "- - your answer" }),
  );
  const panel = el(
    "section",
    { class: "ex-motion-panel", id: panelId, "aria-label": "Your answer in motion" },
    status,
    diagnoses,
    legend,
    qBox,
    eBox,
  );
  panel.hidden = true;
  // in an .ex-actions row: the same look as the Check and Hint buttons
  const root = el("div", { class: "ex-motion" }, el("div", { class: "ex-actions" }, button), panel);
  root.hidden = true;

  /** @type {{answer: string, format: "latex" | "text"} | null} */
  let offered = null;
  /** @type {uPlot[]} */
  let plots = [];
  let running = false;
  const resize = new ResizeObserver(() => {
    for (const plot of plots) plot.setSize({ width: width(), height: HEIGHT });
  });
  resize.observe(root);

  function width() {
    return Math.max(240, Math.floor(panel.clientWidth || root.clientWidth || 400));
  }

  function clearPlots() {
    for (const plot of plots) plot.destroy();
    plots = [];
  }

  /** @param {MotionReply} reply */
  function show(reply) {
    root.dataset.state = "shown";
    status.textContent = `From ${describeStart(reply)} for ${reply.t.at(-1)} s.`;
    diagnoses.replaceChildren(
      ...reply.diagnoses.map((d) =>
        setLessonHtml(el("li", { "data-kind": d.kind }), d.message_html || escape(d.message)),
      ),
    );
    clearPlots();
    const axis = { stroke: "#555", grid: { stroke: "#eee" }, ticks: { stroke: "#ddd" } };
    const options = (title, series) => ({
      title,
      width: width(),
      height: HEIGHT,
      scales: { x: { time: false } },
      legend: { live: false },
      axes: [{ ...axis, label: "t (s)" }, { ...axis }],
      series: [{ label: "t" }, ...series],
    });
    const n = reply.coordinates.length;
    const qSeries = [];
    const qData = [reply.t];
    reply.coordinates.forEach((name, i) => {
      const stroke = TRUE_COLORS[i % TRUE_COLORS.length];
      qSeries.push({ label: `${name} (true)`, stroke, width: 2 });
      qData.push(reply.expected.q.map((row) => row[i]));
      // one coordinate: the answer in its own colour; several: each pair shares one
      const mine = n > 1 ? stroke : ANSWER_COLOR;
      qSeries.push({ label: `${name} (yours)`, stroke: mine, width: 2, dash: [6, 4] });
      qData.push(reply.answer.q.map((row) => (row === null ? null : row[i])));
    });
    plots.push(new uPlot(options("Coordinates q(t)", qSeries), /** @type {any} */ (qData), qBox));
    const eSeries = [
      { label: "T + V (true)", stroke: "#111", width: 2 },
      { label: "T + V (yours)", stroke: ANSWER_COLOR, width: 2, dash: [6, 4] },
    ];
    const eData = [reply.t, reply.expected.energy, reply.answer.energy];
    const eTitle = "Energy T + V of the true system (J)";
    plots.push(new uPlot(options(eTitle, eSeries), /** @type {any} */ (eData), eBox));
  }

  async function run() {
    if (running || !offered) return;
    running = true;
    button.setAttribute("aria-busy", "true");
    root.dataset.state = "running";
    status.textContent = "Simulating your answer beside the true model…";
    diagnoses.replaceChildren();
    clearPlots();
    try {
      show(await postMotion(exercise.id, offered));
    } catch (err) {
      root.dataset.state = "error";
      const detail = err instanceof ApiError ? err.detail : err.message;
      const lead = err.status === 422 ? "No motion to show" : "Could not simulate";
      const said = `${lead}: ${detail}`;
      setLessonHtml(status, mathText(said)); // the reason's $…$ math, typeset
    } finally {
      running = false;
      button.removeAttribute("aria-busy");
    }
  }

  button.addEventListener("click", () => {
    const open = panel.hidden;
    panel.hidden = !open;
    button.setAttribute("aria-expanded", String(open));
    button.textContent = open ? "Hide the motion" : "See your answer move";
    if (open) run();
  });

  return {
    root,
    /** After a check: offer the motion of this answer (a new answer closes the old one). */
    offer(/** @type {string} */ answer, /** @type {"latex" | "text"} */ format) {
      if (!exercise.motion) return;
      offered = { answer, format };
      root.hidden = false;
      if (!panel.hidden) run();
    },
  };
}

/** @param {MotionReply} reply */
function describeStart(reply) {
  const q = reply.coordinates.map((c, i) => `${c} = ${round(reply.q0[i])}`).join(", ");
  const moving = reply.qd0.some((v) => v !== 0);
  if (!moving) return `${q} at rest`;
  const v = reply.coordinates.map((c, i) => `${c}_dot = ${round(reply.qd0[i])}`).join(", ");
  return `${q}, ${v}`;
}

function round(x) {
  return String(Number(x.toPrecision(3)));
}

/** Plain text with `$…$` math → HTML whose math KaTeX renders (the rest escaped). */
function mathText(text) {
  return text
    .split(/\$([^$]+)\$/)
    .map((part, i) => (i % 2 ? `<span class="math inline">${escape(part)}</span>` : escape(part)))
    .join("");
}

const ENTITIES = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" };

function escape(text) {
  return text.replace(/[&<>"]/g, (c) => ENTITIES[c] || c);
}
