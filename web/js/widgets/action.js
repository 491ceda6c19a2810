// The "action" widget: S[q + εδ] against ε around the true motion (lesson "The principle
// of stationary action"). The student shapes δ(t) = Σ a_k sin(kπt/t_f) with one slider per
// mode and coordinate, sets the duration t_f and the initial state, and picks ε; the server
// (POST /api/systems/{id}/action) simulates the true path, integrates L along the perturbed
// paths and sends S(ε), dS/dε and d²S/dε² at 0, the Hessian of S in the mode amplitudes
// and the formulas in LaTeX. Options (from the lesson's ```{widget} block):
//   duration, duration_max, modes, amplitudes ([[a_11, …], …]), amplitude_max, eps_max,
//   q0, qd0, params.

import uPlot from "uplot";
import { errorText, getSystem, postAction } from "../api.js";
import { el, throttle } from "../dom.js";
import { slider } from "../sliders.js";
import { renderTex } from "../tex.js";
import { formatValue, mountArguments } from "./index.js";

const COLORS = ["#3b4fd8", "#d8573b", "#2f9e44"];
const EPS_SAMPLES = 41;
let counter = 0;

/**
 * @param {HTMLElement} node
 * @param {any} second  options, or {options, system, lesson}
 * @param {any} [third]  the system id
 */
export async function mount(node, second, third) {
  const { options, system: systemId, lesson } = mountArguments(node, second, third);
  const prefix = `action-${++counter}`;
  const sys = await getSystem(systemId);
  const coords = sys.coordinates || [];
  const n = coords.length;
  const modes = Math.max(1, Math.min(6, Number(options.modes) || 3));
  const ampMax = Number(options.amplitude_max) || 1;
  const epsMax = Number(options.eps_max) || 1;
  const params = options.params || lesson?.params || undefined;
  const state = {
    duration: Number(options.duration) || 1,
    q0: (options.q0 || lesson?.q0 || coords.map(() => 0)).map(Number),
    qd0: (options.qd0 || lesson?.qd0 || coords.map(() => 0)).map(Number),
    a: Array.from({ length: n }, (_, i) =>
      Array.from({ length: modes }, (_, k) => Number(options.amplitudes?.[i]?.[k] ?? 0)),
    ),
    eps: Number(options.eps ?? 0.5 * epsMax),
  };
  const durationMax = Number(options.duration_max) || 4;

  // --- layout ---------------------------------------------------------------------
  const status = el("p", { class: "widget-status", role: "status", "aria-live": "polite" });
  const formula = el("div", { class: "widget-formula" });
  const lagrangian = el("div", { class: "widget-formula" });
  const sPlotBox = el("figure", { class: "widget-plot", "aria-label": "S against ε" });
  const pathBox = el("figure", { class: "widget-plot", "aria-label": "the paths" });
  const readout = el("div", { class: "widget-readout", "aria-live": "polite" });
  const second2 = el("div", { class: "widget-formula" });
  const perturbation = el("div", { class: "widget-formula" });
  const discrete = el("div", { class: "widget-discrete" });

  const pathSet = el("fieldset", { class: "widget-fieldset" }, el("legend", { text: "The true path" }));
  const ampSet = el(
    "fieldset",
    { class: "widget-fieldset" },
    el("legend", { text: "The perturbation δ(t): amplitudes of sin(kπt/t_f)" }),
  );
  const epsSet = el("fieldset", { class: "widget-fieldset" }, el("legend", { text: "The path shown" }));

  const durationSlider = slider(
    {
      name: "tf",
      latex: "t_f",
      unit: "s",
      description: "duration",
      min: 0.1,
      max: durationMax,
      step: 0.05,
      value: state.duration,
    },
    prefix,
    (_name, v) => {
      state.duration = v;
      request(true);
    },
  );
  pathSet.append(durationSlider.element);
  coords.forEach((c, i) => {
    const lim = c.unit === "rad" ? 3.14 : 2;
    const s = slider(
      {
        name: `q0-${i}`,
        latex: `${c.latex}(0)`,
        unit: c.unit,
        description: "at t = 0",
        min: -lim,
        max: lim,
        step: c.unit === "rad" ? 0.02 : 0.01,
        value: state.q0[i],
      },
      prefix,
      (_name, v) => {
        state.q0[i] = v;
        request(true);
      },
    );
    pathSet.append(s.element);
  });

  /** @type {ReturnType<typeof slider>[][]} */
  const ampSliders = [];
  coords.forEach((c, i) => {
    const row = [];
    for (let k = 0; k < modes; k += 1) {
      const sub = n === 1 ? `${k + 1}` : `${k + 1}`;
      const s = slider(
        {
          name: `a-${i}-${k}`,
          latex: n === 1 ? `a_{${sub}}` : `a_{${sub}}\\ (${c.latex})`,
          unit: c.unit,
          description: `sin(${k + 1}πt/t_f)`,
          min: -ampMax,
          max: ampMax,
          step: ampMax / 50,
          value: state.a[i][k],
        },
        prefix,
        (_name, v) => {
          state.a[i][k] = v;
          request(false);
        },
      );
      row.push(s);
      ampSet.append(s.element);
    }
    ampSliders.push(row);
  });
  const lowestButton = el("button", {
    type: "button",
    class: "widget-button",
    text: "Show the direction that lowers S most",
    title: "Set the amplitudes to the eigenvector of the smallest eigenvalue of the Hessian",
  });
  const zeroButton = el("button", { type: "button", class: "widget-button", text: "Only mode 1" });
  ampSet.append(el("div", { class: "widget-buttons" }, lowestButton, zeroButton));

  const epsStep = (2 * epsMax) / (EPS_SAMPLES - 1);
  const epsSlider = slider(
    {
      name: "eps",
      latex: "\\varepsilon",
      unit: "",
      description: "path q + εδ",
      min: -epsMax,
      max: epsMax,
      step: epsStep,
      value: state.eps,
    },
    prefix,
    (_name, v) => {
      state.eps = v;
      drawEps();
    },
  );
  epsSet.append(epsSlider.element);

  node.classList.add("widget-box");
  node.replaceChildren(
    el("h3", { class: "widget-title", text: "Explore: the action around the true motion" }),
    formula,
    lagrangian,
    el(
      "div",
      { class: "widget-grid" },
      el("div", { class: "widget-controls" }, pathSet, ampSet, epsSet),
      el("div", { class: "widget-plots" }, sPlotBox, pathBox),
    ),
    status,
    readout,
    perturbation,
    second2,
    discrete,
  );

  // --- plots ----------------------------------------------------------------------
  const axis = { stroke: "#555", grid: { stroke: "#eee" }, ticks: { stroke: "#ddd" } };
  const width = (box) => Math.max(240, Math.floor(box.clientWidth || 360));
  const sPlot = new uPlot(
    {
      title: "S[q + εδ] − S[q]  (J s)",
      width: width(sPlotBox),
      height: 220,
      scales: { x: { time: false } },
      legend: { live: false },
      axes: [{ ...axis, label: "ε" }, { ...axis, size: 60 }],
      series: [
        { label: "ε" },
        { label: "S(ε) − S(0)", stroke: COLORS[0], width: 2 },
        { label: "½ ε² d²S/dε²", stroke: "#999", width: 1, dash: [5, 4] },
        {
          label: "this path",
          stroke: COLORS[1],
          width: 0,
          paths: () => null,
          points: { show: true, size: 9, fill: COLORS[1] },
        },
      ],
    },
    [[], [], [], []],
    sPlotBox,
  );
  const pathSeries = [{ label: "t" }];
  coords.forEach((c, i) => {
    pathSeries.push({ label: `${c.name} true`, stroke: COLORS[i % 3], width: 2 });
    pathSeries.push({ label: `${c.name} + εδ`, stroke: COLORS[i % 3], width: 1.5, dash: [6, 4] });
  });
  const pathPlot = new uPlot(
    {
      title: "The true path and the perturbed one",
      width: width(pathBox),
      height: 200,
      scales: { x: { time: false } },
      legend: { live: false },
      axes: [{ ...axis, label: "t (s)" }, { ...axis, size: 50 }],
      series: pathSeries,
    },
    [[], ...coords.flatMap(() => [[], []])],
    pathBox,
  );
  new ResizeObserver(() => {
    sPlot.setSize({ width: width(sPlotBox), height: 220 });
    pathPlot.setSize({ width: width(pathBox), height: 200 });
  }).observe(node);

  // --- data -----------------------------------------------------------------------
  /** @type {any} */
  let data = null;
  /** @type {any[]} */
  let lastDiscrete = [];
  /** @type {AbortController | null} */
  let inflight = null;
  let staticDone = false;

  function setBusy(busy, text = "") {
    status.classList.toggle("error", false);
    status.replaceChildren(
      ...(busy ? [el("span", { class: "spinner", "aria-hidden": "true" })] : []),
      el("span", { text }),
    );
    node.setAttribute("aria-busy", busy ? "true" : "false");
  }

  // the discrete check (two integrator runs) only when the true path changed
  let discreteStale = true;
  async function run() {
    const withDiscrete = discreteStale;
    discreteStale = false;
    inflight?.abort();
    const controller = new AbortController();
    inflight = controller;
    setBusy(true, "Integrating the action…");
    const steps = Math.min(500, Math.max(20, Math.round(state.duration / 0.02)));
    try {
      const reply = await postAction(
        systemId,
        {
          params,
          q0: state.q0,
          qd0: state.qd0,
          duration: state.duration,
          amplitudes: state.a,
          eps_max: epsMax,
          eps_samples: EPS_SAMPLES,
          discrete_steps: withDiscrete ? steps : 0,
        },
        { signal: controller.signal },
      );
      if (controller !== inflight) return;
      data = reply;
      if (withDiscrete) lastDiscrete = reply.discrete;
      show();
      setBusy(false, "");
    } catch (err) {
      discreteStale = discreteStale || withDiscrete;
      if (err.name === "AbortError") return;
      setBusy(false, `Could not compute the action: ${errorText(err)}`);
      status.classList.add("error");
    }
  }
  const throttled = throttle(() => run(), 200);
  /** @param {boolean} pathChanged  the true path changed (duration, initial state) */
  function request(pathChanged) {
    discreteStale = discreteStale || pathChanged;
    throttled();
  }

  function show() {
    if (!staticDone) {
      renderTex(formula, data.latex.action, { display: true });
      renderTex(lagrangian, data.latex.lagrangian, { display: true });
      renderTex(second2, data.latex.second_variation, { display: true });
      staticDone = true;
    }
    renderTex(perturbation, data.latex.perturbation, { display: true });
    const S = data.S.map((s) => s - data.S0);
    const quad = data.eps.map((e) => 0.5 * data.d2S * e * e);
    sPlot.setData([data.eps, S, quad, data.eps.map(() => null)]);
    drawEps();
    showReadout();
    showDiscrete();
  }

  function drawEps() {
    if (!data) return;
    const k = data.eps.reduce(
      (best, e, i) => (Math.abs(e - state.eps) < Math.abs(data.eps[best] - state.eps) ? i : best),
      0,
    );
    const marker = data.eps.map((_, i) => (i === k ? data.S[i] - data.S0 : null));
    sPlot.setData([sPlot.data[0], sPlot.data[1], sPlot.data[2], marker]);
    const cols = [data.t];
    for (let i = 0; i < n; i += 1) {
      cols.push(data.q.map((row) => row[i]));
      cols.push(data.q.map((row, j) => row[i] + data.eps[k] * data.delta[j][i]));
    }
    pathPlot.setData(cols);
    epsNote.textContent = `At ε = ${formatValue(data.eps[k])}: S − S(0) = ${formatValue(
      data.S[k] - data.S0,
    )} J s.`;
  }

  const epsNote = el("p", { class: "widget-note" });
  epsSet.append(epsNote);

  function showReadout() {
    const lam = data.eigenvalues;
    const rel = Math.abs(data.dS) / Math.max(Math.abs(data.S0), 1e-12);
    const alongDelta =
      data.d2S > 0
        ? "positive: along this δ the true path has the least action."
        : data.d2S < 0
          ? "negative: along this δ the true path has the most action (the curve bends down)."
          : "zero: δ is zero.";
    let verdict;
    if (data.classification === "minimum") {
      verdict = `Among all perturbations made of these ${modes} mode${modes > 1 ? "s" : ""}, the true path is a minimum of S: every eigenvalue of the Hessian is positive (the smallest is ${formatValue(lam[0])}).`;
    } else if (data.classification === "saddle") {
      verdict = `The true path is a saddle point of S: ${data.negative} independent perturbation${
        data.negative > 1 ? "s" : ""
      } of these modes lower S (smallest eigenvalue ${formatValue(lam[0])}). It is still stationary.`;
    } else {
      verdict = `The smallest eigenvalue of the Hessian is zero (${formatValue(lam[0])}): a conjugate point, where minimum turns into saddle.`;
    }
    readout.replaceChildren(
      el(
        "p",
        {},
        el("strong", { text: "Slope at ε = 0: " }),
        `dS/dε = ${formatValue(data.dS)} J s, ${formatValue(rel)} of S(0) = ${formatValue(
          data.S0,
        )} J s — zero up to the quadrature error: the true path is stationary.`,
      ),
      el(
        "p",
        {},
        el("strong", { text: "Curvature: " }),
        `d²S/dε² = ${formatValue(data.d2S)} J s, ${alongDelta}`,
      ),
      el("p", { class: `widget-verdict ${data.classification}` }, verdict),
    );
  }

  function showDiscrete() {
    const rows = lastDiscrete.map((d) =>
      el(
        "tr",
        {},
        el("td", { text: d.integrator }),
        el("td", { text: formatValue(d.dt) }),
        el("td", { text: formatValue(d.action, 6) }),
        el("td", { text: formatValue(d.residual / Math.max(d.momentum, 1e-300)) }),
      ),
    );
    if (!rows.length) return;
    const formulaBox = el("div", { class: "widget-formula" });
    renderTex(formulaBox, data.latex.discrete_lagrangian, { display: true });
    discrete.replaceChildren(
      el("h4", { text: "The discrete action: what a variational integrator keeps stationary" }),
      formulaBox,
      el(
        "table",
        { class: "widget-table" },
        el(
          "thead",
          {},
          el(
            "tr",
            {},
            el("th", { scope: "col", text: "path from" }),
            el("th", { scope: "col", text: "step h (s)" }),
            el("th", { scope: "col", text: "S_d (J s)" }),
            el("th", {
              scope: "col",
              text: "residual of ∂S_d/∂q_k = 0 (relative to the momentum)",
            }),
          ),
        ),
        el("tbody", {}, ...rows),
      ),
      el("p", {
        class: "widget-note",
        text: `True path: S = ${formatValue(data.S0, 6)} J s (RK4 at 1 ms, Simpson).`,
      }),
    );
  }

  lowestButton.addEventListener("click", () => {
    if (!data) return;
    const size = Math.max(0.3 * ampMax, ...state.a.flat().map(Math.abs));
    data.lowest.forEach((row, i) =>
      row.forEach((v, k) => {
        state.a[i][k] = Number((v * Math.min(size, ampMax)).toFixed(2));
        ampSliders[i][k].set(state.a[i][k]);
      }),
    );
    request(false);
  });
  zeroButton.addEventListener("click", () => {
    state.a.forEach((row, i) =>
      row.forEach((_, k) => {
        state.a[i][k] = k === 0 && i === 0 ? 0.3 * ampMax : 0;
        ampSliders[i][k].set(state.a[i][k]);
      }),
    );
    request(false);
  });

  await run();
}
