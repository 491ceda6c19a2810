// "See your answer move": after a check of an exercise whose answer is a piece of a model
// (an equation of motion, q̈, an entry of D or g, T, V, …), the model the answer implies is
// simulated on the server beside the true one (POST /api/exercises/{id}/motion) and shown
// here: q(t) of both overlaid, the true energy T + V along both motions, and the sentences
// that read the difference ("… it falls up: the sign of the gravity term is flipped").
// A button opens it (keyboard: Enter or Space); after a wrong check of an equation of
// motion or a q̈ (`exercise.motion_opens`) it opens by itself, once per try, leaving the
// focus in the answer box. The charts follow the column's width, so it reads on a phone.
//
// Play/pause and a time scrubber move a cursor over the plots and, when the page has a
// live session (`session()`), its 3D view: the session plays the two motions back — the
// true system along the expected one, a translucent ghost of it along the answer's —
// instead of its live motion, which resumes when the overlay closes or a new answer
// comes (PUT/PATCH/DELETE /api/sessions/{id}/playback). The overlay keeps its own clock
// (the server's runs at the same rate) and tells the server only play, pause and seeks.

import uPlot from "uplot";
import { ApiError, endPlayback, postMotion, seekPlayback, startPlayback } from "./api.js";
import { el } from "./dom.js";
import { setLessonHtml } from "./markdown.js";

const HEIGHT = 170;
/** Seeks sent while the scrubber is dragged: at most one per this many ms. */
const SEEK_EVERY_MS = 100;
/** Largest |q| the session's playback takes (the API's coordinate limit). */
const Q_LIMIT = 1e6;
const TRUE_COLORS = ["#3b4fd8", "#2f9e44", "#ae3ec9", "#1098ad", "#495057", "#f08c00"];
const ANSWER_COLOR = "#d8573b";

/**
 * @typedef {import("./api.js").MotionReply} MotionReply
 * @typedef {MotionReply["diagnoses"][number]} Diagnosis
 */

/**
 * The motion widget of one exercise: hidden until `offer` is called after a check.
 * @param {{id: string, motion?: boolean, motion_opens?: boolean}} exercise
 * @param {{base: string, session?: () => string | null | undefined}} options  `base`
 *   prefixes the element ids; `session` names the live session whose 3D view shows the
 *   ghost (none: the plots only)
 */
export function mountMotion(exercise, { base, session = () => null }) {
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
  const play = el("button", { type: "button", class: "ex-motion-play", text: "Pause" });
  const scrub = /** @type {HTMLInputElement} */ (
    el("input", {
      type: "range",
      class: "ex-motion-time",
      id: `${base}-motion-time`,
      min: "0",
      max: "1",
      step: "0.01",
      value: "0",
      "aria-label": "Time of the motion (s)",
    })
  );
  const clock = el("output", { class: "ex-motion-clock", for: scrub.id, text: "t = 0.00 s" });
  const ghostNote = el("p", { class: "ex-motion-ghost muted" });
  const controls = el(
    "div",
    { class: "ex-motion-controls ex-actions" },
    play,
    el("label", { class: "ex-motion-scrub" }, scrub),
    clock,
  );
  controls.hidden = true;
  ghostNote.hidden = true;
  const panel = el(
    "section",
    { class: "ex-motion-panel", id: panelId, "aria-label": "Your answer in motion" },
    status,
    diagnoses,
    legend,
    controls,
    ghostNote,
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
  /** The shown motion's playback: its time (s), whether it plays, the session showing it. */
  const pb = { time: 0, duration: 0, playing: false, session: /** @type {string | null} */ (null) };
  let frameRequest = 0;
  let lastFrame = 0;
  let lastSeek = 0;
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

  function drawTime() {
    scrub.value = String(pb.time);
    clock.textContent = `t = ${pb.time.toFixed(2)} s`;
    root.dataset.time = pb.time.toFixed(3);
    for (const plot of plots) {
      const left = plot.valToPos(pb.time, "x");
      if (Number.isFinite(left)) plot.setCursor({ left, top: 10 });
    }
  }

  function tick(/** @type {number} */ now) {
    frameRequest = 0;
    if (!pb.playing) return;
    pb.time = Math.min(pb.duration, pb.time + Math.max(0, now - lastFrame) / 1000);
    lastFrame = now;
    if (pb.time >= pb.duration) setPlaying(false, { tell: false }); // the server stops too
    drawTime();
    if (pb.playing) frameRequest = requestAnimationFrame(tick);
  }

  /** Play or pause the overlay, and the session's view with it (`tell`). */
  function setPlaying(/** @type {boolean} */ on, { tell = true } = {}) {
    if (on && pb.time >= pb.duration) pb.time = 0; // from the start again
    pb.playing = on;
    play.textContent = on ? "Pause" : "Play";
    play.setAttribute("aria-pressed", String(on));
    if (on && !frameRequest) {
      lastFrame = performance.now();
      frameRequest = requestAnimationFrame(tick);
    }
    if (tell) seek({ time: pb.time, playing: on });
  }

  function seek(/** @type {{time?: number, playing?: boolean}} */ body) {
    if (pb.session) seekPlayback(pb.session, body).catch(() => ghostGone());
  }

  function ghostGone() {
    pb.session = null;
    root.dataset.ghost = "off";
    ghostNote.textContent = "The 3D view is not showing this motion (its session ended).";
  }

  /** The two motions to the live session's 3D view: the true system and the ghost. */
  async function showGhost(/** @type {MotionReply} */ reply) {
    const sid = session();
    ghostNote.hidden = false;
    if (!sid) {
      root.dataset.ghost = "off";
      ghostNote.textContent = "";
      ghostNote.hidden = true;
      return;
    }
    // a runaway answer's samples beyond what a session takes: no ghost there
    const fits = (/** @type {number[] | null} */ row) =>
      row !== null && row.every((x) => Number.isFinite(x) && Math.abs(x) <= Q_LIMIT);
    const body = {
      t: reply.t,
      expected: reply.expected.q,
      answer: reply.answer.q.map((row) => (fits(row) ? row : null)),
      time: pb.time,
      playing: pb.playing,
    };
    try {
      await startPlayback(sid, body);
      pb.session = sid;
      root.dataset.ghost = "on";
      ghostNote.textContent =
        "In the 3D view: your answer's system, translucent orange, moves beside the true one.";
    } catch {
      ghostGone();
      ghostNote.textContent = "The 3D view could not show this motion; the plots do.";
    }
  }

  /** Back to the live motion in the 3D view (the overlay closed, or a new answer). */
  function leave() {
    pb.playing = false;
    if (frameRequest) cancelAnimationFrame(frameRequest);
    frameRequest = 0;
    if (pb.session) endPlayback(pb.session);
    pb.session = null;
    root.dataset.ghost = "off";
  }

  play.addEventListener("click", () => setPlaying(!pb.playing));
  scrub.addEventListener("input", () => {
    pb.time = Number(scrub.value);
    if (pb.playing) setPlaying(false, { tell: false });
    drawTime();
    const now = performance.now();
    if (now - lastSeek >= SEEK_EVERY_MS) {
      lastSeek = now;
      seek({ time: pb.time, playing: false });
    }
  });
  scrub.addEventListener("change", () => seek({ time: pb.time, playing: false }));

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
    pb.duration = reply.t.at(-1) ?? 0;
    pb.time = 0;
    scrub.max = String(pb.duration);
    controls.hidden = false;
    setPlaying(true, { tell: false });
    drawTime();
    return showGhost(reply);
  }

  async function run() {
    if (running || !offered) return;
    running = true;
    button.setAttribute("aria-busy", "true");
    root.dataset.state = "running";
    status.textContent = "Simulating your answer beside the true model…";
    diagnoses.replaceChildren();
    clearPlots();
    leave();
    controls.hidden = true;
    ghostNote.hidden = true;
    try {
      await show(await postMotion(exercise.id, offered));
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

  /** Open or close the overlay (the focus stays where it is). */
  function setOpen(/** @type {boolean} */ open) {
    panel.hidden = !open;
    button.setAttribute("aria-expanded", String(open));
    button.textContent = open ? "Hide the motion" : "See your answer move";
    if (open) run();
    else leave();
  }

  button.addEventListener("click", () => setOpen(panel.hidden === true));

  return {
    root,
    /**
     * After a check: offer the motion of this answer (a new answer replaces the old one).
     * `wrong`: the check said incorrect — an equation of motion then opens by itself.
     */
    offer(
      /** @type {string} */ answer,
      /** @type {"latex" | "text"} */ format,
      { wrong = false } = {},
    ) {
      if (!exercise.motion) return;
      offered = { answer, format };
      root.hidden = false;
      if (!panel.hidden) run();
      else if (wrong && exercise.motion_opens) setOpen(true);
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
