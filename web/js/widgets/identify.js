// The "identify" widget: least-squares identification of θ in Y(q, q̇, q̈) θ = τ from a
// simulated, noisy experiment (lesson "Linearity in the parameters"). The student picks
// the parametrization (the base set, the lecture's 6 or 9 parameters), the noise level and
// the channel it is added to, and the duration of the experiment; the server
// (POST /api/systems/{id}/identify) simulates, stacks Y and solves. The chart shows each
// estimate divided by its true value (1 = exact) with ±2σ bars; grey hollow points are the
// θ_j that no experiment can determine. Options: duration, noise, channel, form, q_star,
// params.

import uPlot from "uplot";
import { errorText, getIdentifyForms, postIdentify } from "../api.js";
import { el, throttle } from "../dom.js";
import { slider } from "../sliders.js";
import { renderTex, tex } from "../tex.js";
import { formatValue, mountArguments } from "./index.js";

const COLORS = { ok: "#3b4fd8", no: "#8a8fa0", truth: "#2f9e44", fit: "#d8573b" };
const CHANNELS = [
  { name: "tau", label: "τ (the torques)" },
  { name: "q", label: "q (the angles)" },
  { name: "qd", label: "q̇ (the rates)" },
  { name: "qdd", label: "q̈ (the accelerations)" },
];
const SUBSCRIPT = "₀₁₂₃₄₅₆₇₈₉";
const sub = (k) => String(k).replace(/\d/g, (d) => SUBSCRIPT[Number(d)]);
let counter = 0;

/**
 * @param {HTMLElement} node
 * @param {any} second  options, or {options, system, lesson}
 * @param {any} [third]  the system id
 */
export async function mount(node, second, third) {
  const { options, system: systemId, lesson } = mountArguments(node, second, third);
  const prefix = `identify-${++counter}`;
  const list = await getIdentifyForms(systemId);
  const forms = list.forms || [];
  const state = {
    form: options.form || "base",
    noise: Number(options.noise ?? 0.05),
    channel: options.channel || "tau",
    duration: Number(options.duration || 10),
    seed: 0,
  };
  const params = options.params || lesson?.params || undefined;
  const qStar = options.q_star || undefined;

  // --- controls -----------------------------------------------------------------------
  const formSet = el("fieldset", { class: "widget-fieldset" }, el("legend", { text: "Which θ" }));
  for (const f of forms) {
    const id = `${prefix}-form-${f.name}`;
    const input = /** @type {HTMLInputElement} */ (
      el("input", { type: "radio", name: `${prefix}-form`, id, value: f.name })
    );
    input.checked = f.name === state.form;
    input.addEventListener("change", () => {
      state.form = f.name;
      request();
    });
    formSet.append(
      el(
        "div",
        { class: "widget-radio" },
        input,
        el("label", { for: id, text: `${f.title} (${f.size} parameters)` }),
      ),
    );
  }
  const expSet = el(
    "fieldset",
    { class: "widget-fieldset" },
    el("legend", { text: "The experiment and its measurements" }),
  );
  const noiseSlider = slider(
    {
      name: "noise",
      latex: "\\sigma",
      unit: "",
      description: "noise, fraction of the RMS",
      min: 0,
      max: 0.3,
      step: 0.005,
      value: state.noise,
    },
    prefix,
    (_n, v) => {
      state.noise = v;
      request();
    },
  );
  const durationSlider = slider(
    {
      name: "duration",
      latex: "T",
      unit: "s",
      description: "duration of the experiment",
      min: 1,
      max: 30,
      step: 0.5,
      value: state.duration,
    },
    prefix,
    (_n, v) => {
      state.duration = v;
      request();
    },
  );
  const channelId = `${prefix}-channel`;
  const channel = /** @type {HTMLSelectElement} */ (el("select", { id: channelId }));
  for (const c of CHANNELS) {
    const option = /** @type {HTMLOptionElement} */ (el("option", { value: c.name, text: c.label }));
    option.selected = c.name === state.channel;
    channel.append(option);
  }
  channel.addEventListener("change", () => {
    state.channel = channel.value;
    request();
  });
  const runButton = el("button", {
    type: "button",
    class: "widget-button primary",
    text: "Run again (new noise)",
  });
  runButton.addEventListener("click", () => {
    state.seed += 1;
    run();
  });
  expSet.append(
    noiseSlider.element,
    el(
      "div",
      { class: "widget-select" },
      el("label", { for: channelId, text: "noise added to" }),
      channel,
    ),
    durationSlider.element,
    el("div", { class: "widget-buttons" }, runButton),
  );

  // --- output -------------------------------------------------------------------------
  const status = el("p", { class: "widget-status", role: "status", "aria-live": "polite" });
  const formula = el("div", { class: "widget-formula" });
  const chartBox = el("figure", {
    class: "widget-plot",
    "aria-label": "estimated over true value for every parameter",
  });
  const tauBox = el("figure", { class: "widget-plot", "aria-label": "measured and fitted torques" });
  const summary = el("div", { class: "widget-readout", "aria-live": "polite" });
  const table = el("table", { class: "widget-table" });
  const relations = el("details", { class: "widget-relations" });

  node.classList.add("widget-box");
  node.replaceChildren(
    el("h3", { class: "widget-title", text: "Explore: identify θ from a noisy experiment" }),
    formula,
    el(
      "div",
      { class: "widget-grid" },
      el("div", { class: "widget-controls" }, formSet, expSet),
      el("div", { class: "widget-plots" }, chartBox, tauBox),
    ),
    status,
    summary,
    table,
    relations,
  );

  const axis = { stroke: "#555", grid: { stroke: "#eee" }, ticks: { stroke: "#ddd" } };
  const width = (box) => Math.max(240, Math.floor(box.clientWidth || 360));
  /** @type {any} */
  let data = null;

  /**
   * The y range: every point, its ±2σ bar and the line at 1, with a margin.
   * @returns {[number, number]}
   */
  const yRange = () => {
    let lo = 1;
    let hi = 1;
    for (const th of data?.theta || []) {
      if (th.true === 0) continue;
      const r = th.estimate / th.true;
      const d =
        th.std_error !== null && Number.isFinite(th.std_error)
          ? (2 * th.std_error) / Math.abs(th.true)
          : 0;
      lo = Math.min(lo, r - d);
      hi = Math.max(hi, r + d);
    }
    const pad = Math.max(0.1 * (hi - lo), 0.002);
    return [lo - pad, hi + pad];
  };

  // error bars: ±2σ around each point, drawn on the canvas after the series
  const whiskers = (u) => {
    if (!data) return;
    const { ctx } = u;
    ctx.save();
    ctx.lineWidth = 2 * devicePixelRatio;
    data.theta.forEach((th, i) => {
      if (th.std_error === null || !Number.isFinite(th.std_error) || th.true === 0) return;
      const r = th.estimate / th.true;
      const d = (2 * th.std_error) / Math.abs(th.true);
      const x = u.valToPos(i + 1, "x", true);
      const y0 = u.valToPos(r - d, "y", true);
      const y1 = u.valToPos(r + d, "y", true);
      ctx.strokeStyle = COLORS.ok;
      ctx.beginPath();
      ctx.moveTo(x, y0);
      ctx.lineTo(x, y1);
      ctx.moveTo(x - 5 * devicePixelRatio, y0);
      ctx.lineTo(x + 5 * devicePixelRatio, y0);
      ctx.moveTo(x - 5 * devicePixelRatio, y1);
      ctx.lineTo(x + 5 * devicePixelRatio, y1);
      ctx.stroke();
    });
    ctx.restore();
  };
  const chart = new uPlot(
    {
      title: "Estimate ÷ true value (1 = exact; bars ±2σ)",
      width: width(chartBox),
      height: 230,
      scales: {
        x: { time: false, range: (_u, lo, hi) => [lo - 0.6, hi + 0.6] },
        y: { range: () => yRange() },
      },
      legend: { live: false },
      axes: [
        {
          ...axis,
          incrs: [1],
          values: (_u, splits) => splits.map((v) => (Number.isInteger(v) ? `θ${sub(v)}` : "")),
        },
        { ...axis, size: 50 },
      ],
      series: [
        { label: "θ" },
        { label: "true value", stroke: COLORS.truth, width: 1.5, dash: [6, 4], points: { show: false } },
        {
          label: "identifiable",
          stroke: COLORS.ok,
          paths: () => null,
          points: { show: true, size: 10, fill: COLORS.ok },
        },
        {
          label: "not identifiable",
          stroke: COLORS.no,
          paths: () => null,
          points: { show: true, size: 10, fill: "#fff", width: 2 },
        },
      ],
      hooks: { draw: [whiskers] },
    },
    [[], [], [], []],
    chartBox,
  );
  const tauPlot = new uPlot(
    {
      title: "Torques: measured (noisy) and Y θ̂",
      width: width(tauBox),
      height: 200,
      scales: { x: { time: false } },
      legend: { live: false },
      axes: [{ ...axis, label: "t (s)" }, { ...axis, size: 50, label: "N m" }],
      series: [
        { label: "t" },
        { label: "τ₁ measured", stroke: "#9aa6f0", width: 1 },
        { label: "τ₁ fit", stroke: COLORS.ok, width: 1.5 },
        { label: "τ₂ measured", stroke: "#f0b2a2", width: 1 },
        { label: "τ₂ fit", stroke: COLORS.fit, width: 1.5 },
      ],
    },
    [[], [], [], [], []],
    tauBox,
  );
  new ResizeObserver(() => {
    chart.setSize({ width: width(chartBox), height: 230 });
    tauPlot.setSize({ width: width(tauBox), height: 200 });
  }).observe(node);

  /** @type {AbortController | null} */
  let inflight = null;
  function setBusy(busy, text = "") {
    status.classList.remove("error");
    status.replaceChildren(
      ...(busy ? [el("span", { class: "spinner", "aria-hidden": "true" })] : []),
      el("span", { text }),
    );
    node.setAttribute("aria-busy", busy ? "true" : "false");
  }

  async function run() {
    inflight?.abort();
    const controller = new AbortController();
    inflight = controller;
    setBusy(true, "Running the experiment and solving the least-squares problem…");
    try {
      const reply = await postIdentify(
        systemId,
        {
          params,
          form: state.form,
          duration: state.duration,
          noise: state.noise,
          channel: state.channel,
          seed: state.seed,
          q_star: qStar,
        },
        { signal: controller.signal },
      );
      if (controller !== inflight) return;
      data = reply;
      show();
      setBusy(false, "");
    } catch (err) {
      if (err.name === "AbortError") return;
      setBusy(false, `Could not identify: ${errorText(err)}`);
      status.classList.add("error");
    }
  }
  const request = throttle(() => run(), 250);

  function show() {
    renderTex(formula, `${data.latex.model},\\qquad ${data.latex.least_squares}`, {
      display: true,
    });
    const xs = data.theta.map((_, i) => i + 1);
    const ratio = (th) => (th.true !== 0 ? th.estimate / th.true : null);
    chart.setData([
      xs,
      xs.map(() => 1),
      data.theta.map((th) => (th.identifiable ? ratio(th) : null)),
      data.theta.map((th) => (th.identifiable ? null : ratio(th))),
    ]);
    const m = data.tau_measured;
    const f = data.tau_fit;
    tauPlot.setData([
      data.t,
      m.map((r) => r[0]),
      f.map((r) => r[0]),
      m.map((r) => r[1] ?? null),
      f.map((r) => r[1] ?? null),
    ]);
    const missing = data.size - data.rank;
    const worst = data.theta
      .filter((th) => th.identifiable && th.true !== 0)
      .reduce((w, th) => Math.max(w, Math.abs(th.estimate / th.true - 1)), 0);
    summary.replaceChildren(
      el(
        "p",
        {},
        el("strong", { text: "Rank: " }),
        `the stacked regressor W (${data.samples} samples × ${data.tau_fit[0]?.length ?? 1} joints = ${
          data.samples * (data.tau_fit[0]?.length ?? 1)
        } rows, ${data.size} columns) has rank ${data.rank} of ${data.size}.`,
        missing
          ? ` ${missing} combination${missing > 1 ? "s" : ""} of θ change${
              missing > 1 ? "" : "s"
            } no torque at all: those θⱼ (hollow grey) cannot be found from any motion — the estimate shown is just the smallest θ that fits.`
          : " Every θⱼ is identifiable.",
      ),
      el(
        "p",
        {},
        el("strong", { text: "Fit: " }),
        `RMS residual ${formatValue(data.residual_rms)} N m, ${formatValue(
          100 * data.relative_residual,
        )} % of the measured torque; largest error of an identifiable θⱼ: ${formatValue(
          100 * worst,
        )} %.`,
      ),
    );
    const head = el(
      "tr",
      {},
      ...["", "θⱼ in the physical parameters", "true", "estimate", "±σ", ""].map((t) =>
        el("th", { scope: "col", text: t }),
      ),
    );
    table.replaceChildren(
      el("caption", { text: `θ: ${data.title}` }),
      el("thead", {}, head),
      el(
        "tbody",
        {},
        ...data.theta.map((th, i) =>
          el(
            "tr",
            { class: th.identifiable ? "" : "not-identifiable" },
            el("th", { scope: "row", text: `θ${sub(i + 1)}` }),
            el("td", {}, tex(th.latex)),
            el("td", { text: formatValue(th.true, 4) }),
            el("td", { text: formatValue(th.estimate, 4) }),
            el("td", { text: th.std_error === null ? "—" : formatValue(th.std_error, 2) }),
            el("td", { text: th.identifiable ? "" : "not identifiable" }),
          ),
        ),
      ),
    );
    if (data.relations.length) {
      relations.hidden = false;
      relations.replaceChildren(
        el("summary", { text: "Why these combinations: the merged columns of Y" }),
        el("ul", {}, ...data.relations.map((r) => el("li", {}, tex(r)))),
      );
    } else relations.hidden = true;
  }

  await run();
}
