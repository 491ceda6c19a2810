// The "grasp" widget (lesson "Holding a box with two fingers"): the four joint torques
// become fingertip forces F_i = J_i^{-T} τ_i, and the box between the fingertips is held
// only if F_1 + F_2 + m g = 0 (with no net moment) and each force lies in its friction cone.
//
// GET /api/systems/{id}/grasp gives J_i, τ_i = J_iᵀ F_i and F_i = J_i^{-T} τ_i as LaTeX
// (sympy); POST …/grasp gives, for the pose and torques of the sliders, the forces, the
// balance, the verdict held / slips / accelerates, the points of the drawing, and the
// torques that would hold the box with the chosen squeeze ("Hold it").
// Options (```{widget} block): q (the pose), tau (initial torques; default: the balance),
// box_mass, mu, squeeze, box_height (m, only drawn).

import { errorText, getGraspModel, getSystem, postGrasp } from "../api.js";
import { el, throttle } from "../dom.js";
import { slider } from "../sliders.js";
import { tex } from "../tex.js";
import { formatValue, mountArguments, svg } from "./index.js";

const COLORS = { force: "#d8573b", weight: "#2f9e44", net: "#ae3ec9" };
let counter = 0;

/** A number for the readout; round-off (|x| < 1e-9) shows as 0. */
const num = (x) => formatValue(Math.abs(x) < 1e-9 ? 0 : x);
const vec = (v, unit = "N") => `(${v.map(num).join(", ")}) ${unit}`;

/**
 * @param {HTMLElement} node
 * @param {any} second  options, or {options, system, lesson}
 * @param {any} [third]  the system id
 */
export async function mount(node, second, third) {
  const { options, system: systemId, lesson } = mountArguments(node, second, third);
  const prefix = `grasp-${++counter}`;
  const status = el("p", { class: "gr-status", role: "status", "aria-live": "polite" });
  node.classList.add("widget-box");
  node.replaceChildren(
    el("h3", { class: "gr-title", text: "Hold the box: joint torques become fingertip forces" }),
    status,
  );
  const busy = (text) =>
    status.replaceChildren(
      el("span", { class: "spinner", "aria-hidden": "true" }),
      el("span", { text }),
    );
  const fail = (err) => {
    status.classList.add("error");
    status.replaceChildren(el("span", { text: errorText(err) }));
  };
  busy("Deriving the fingertip Jacobians…");
  let sys;
  let model;
  try {
    [sys, model] = await Promise.all([
      getSystem(systemId),
      getGraspModel(systemId),
    ]);
  } catch (err) {
    fail(err);
    return;
  }
  status.replaceChildren();

  const n = sys.coordinates.length;
  const q = (options.q || lesson?.q0 || sys.coordinates.map(() => 0)).map(Number);
  const params = options.params || lesson?.params || undefined;
  const state = {
    tau: options.tau ? options.tau.map(Number) : null,
    box_mass: Number(options.box_mass ?? 0.2),
    mu: Number(options.mu ?? 0.5),
    squeeze: Number(options.squeeze ?? 3),
  };
  const boxHeight = Number(options.box_height ?? 0.06);

  // --- the formulas ---------------------------------------------------------------------
  const formulas = el(
    "details",
    { class: "gr-formulas" },
    el("summary", { text: "The formulas (derived with sympy)" }),
  );
  for (const f of model.fingers) {
    formulas.append(
      el("p", { class: "gr-note", text: `${f.name}: joints ${f.joints.join(", ")}` }),
      tex(f.J, { display: true }),
      tex(f.JT, { display: true }),
      tex(f.F, { display: true }),
    );
  }
  formulas.append(el("p", { class: "gr-note", text: "The box is held when" }));
  for (const b of model.balance) formulas.append(tex(b, { display: true }));

  // --- controls -------------------------------------------------------------------------
  const torqueSet = el("fieldset", {}, el("legend", { text: "Joint torques" }));
  const inputs = sys.inputs.filter((u) => /^tau\d+$/.test(u.name)).slice(0, n);
  /** @type {Map<number, ReturnType<typeof slider>>} */
  const torqueSliders = new Map();
  inputs.forEach((u, k) => {
    const s = slider(
      { ...u, value: 0 },
      prefix,
      (_name, value) => {
        if (state.tau) state.tau[k] = value;
        update();
      },
    );
    torqueSliders.set(k, s);
    torqueSet.append(s.element);
  });
  const boxSet = el("fieldset", {}, el("legend", { text: "Box and contact" }));
  const boxSpecs = [
    { name: "box_mass", latex: "m_b", description: "box mass", min: 0.01, max: 1, unit: "kg" },
    { name: "mu", latex: "\\mu", description: "friction coefficient", min: 0, max: 1.5, unit: "" },
    { name: "squeeze", latex: "N", description: "squeeze (Hold it)", min: 0, max: 10, unit: "N" },
  ];
  for (const spec of boxSpecs) {
    const s = slider(
      { ...spec, value: state[spec.name] },
      prefix,
      (key, value) => {
        state[key] = value;
        update();
      },
    );
    boxSet.append(s.element);
  }
  const hold = el("button", {
    type: "button",
    class: "gr-hold",
    text: "Hold it: set the balancing torques",
  });
  const release = el("button", { type: "button", class: "gr-release", text: "All torques 0" });
  boxSet.append(el("div", { class: "gr-buttons" }, hold, release));
  const poseSet = el(
    "details",
    { class: "gr-pose" },
    el("summary", { text: "Pose of the fingers" }),
  );
  sys.coordinates.forEach((c, k) => {
    const s = slider(
      { ...c, min: -Math.PI, max: Math.PI, value: q[k] },
      `${prefix}-q`,
      (_name, value) => {
        q[k] = value;
        update();
      },
    );
    poseSet.append(s.element);
  });

  const picture = el("figure", { class: "gr-figure" });
  const verdict = el("p", { class: "gr-verdict", role: "status", "aria-live": "polite" });
  const readout = el("div", { class: "gr-readout" });
  node.append(
    formulas,
    el(
      "div",
      { class: "gr-grid" },
      el("div", {}, torqueSet, boxSet, poseSet),
      el("div", {}, picture, verdict, readout),
    ),
  );

  // --- data -----------------------------------------------------------------------------
  let forceScale = 0; // m per N, fixed after the first answer so arrows compare over time
  /** @type {AbortController | null} */
  let inflight = null;
  /** @type {any} */
  let last = null;
  const request = async () => {
    inflight?.abort();
    const controller = new AbortController();
    inflight = controller;
    busy("Computing the forces…");
    try {
      const body = {
        q,
        tau: state.tau || q.map(() => 0),
        box_mass: state.box_mass,
        mu: state.mu,
        squeeze: state.squeeze,
      };
      if (params) body.params = params;
      const r = await postGrasp(systemId, body, { signal: controller.signal });
      if (controller.signal.aborted) return null;
      status.replaceChildren();
      return r;
    } catch (err) {
      if (!controller.signal.aborted) fail(err);
      return null;
    }
  };
  const setTorques = (tau) => {
    state.tau = tau.slice();
    tau.forEach((v, k) => torqueSliders.get(k)?.set(v));
  };
  const run = async () => {
    const r = await request();
    if (!r) return;
    if (!state.tau && r.balance) {
      setTorques(r.balance.tau); // start held: the student then breaks the balance
      return run();
    }
    last = r;
    if (!forceScale) {
      const big = Math.max(state.box_mass * 9.81, ...(r.forces || []).flat().map(Math.abs), 1);
      forceScale = 0.045 / big;
    }
    draw(picture, r, boxHeight, forceScale, state.mu);
    show(verdict, readout, r, state);
  };
  const update = throttle(run, 100);
  hold.addEventListener("click", () => {
    if (!last?.balance) return;
    setTorques(last.balance.tau);
    update();
  });
  release.addEventListener("click", () => {
    setTorques(q.map(() => 0));
    update();
  });
  if (state.tau) setTorques(state.tau);
  await run();
}

/** The verdict and the numbers. */
function show(verdict, readout, r, state) {
  verdict.className = `gr-verdict ${r.verdict}`;
  verdict.replaceChildren(el("strong", { text: r.verdict }), ` — ${r.reason}.`);
  const rows = [];
  if (r.forces) {
    r.forces.forEach((F, i) => {
      const c = r.contacts[i];
      rows.push(
        el(
          "p",
          {},
          `F${i + 1} = J${i + 1}⁻ᵀ τ = ${vec(F)}: presses with ${num(c.normal)} N, `,
          `along the face ${num(c.tangential)} N (the cone allows ${num(c.limit)} N).`,
        ),
      );
    });
    rows.push(
      el(
        "p",
        {},
        `Weight m g = ${vec(r.weight)}; net force F₁ + F₂ + m g = ${vec(r.net)}, `,
        `moment ${num(r.moment)} N m.`,
      ),
    );
  }
  for (const note of r.notes) rows.push(el("p", { class: "gr-note", text: note }));
  if (r.balance) {
    const b = r.balance;
    rows.push(
      el(
        "p",
        { class: "gr-note" },
        `To hold it with a squeeze of ${formatValue(state.squeeze)} N: `,
        `τ = (${b.tau.map(num).join(", ")}) N m. `,
        b.squeeze_min === null
          ? "No squeeze keeps both forces in their cones at this pose."
          : `Least squeeze inside the cones: ${formatValue(b.squeeze_min)} N.`,
      ),
    );
  }
  readout.replaceChildren(...rows);
}

/** The palm, the fingers, the box, the friction cones and the force arrows. */
function draw(figure, r, boxHeight, kf, mu) {
  const pts = Object.values(r.drawing.points);
  const xs = pts.map((p) => p[0]);
  const ys = pts.map((p) => p[1]);
  const [cx, cy] = r.center;
  const drop = Math.max(kf * Math.abs(r.weight[1]), kf * Math.abs(r.net?.[1] ?? 0));
  ys.push(cy - boxHeight / 2, cy - drop - 0.015, cy + boxHeight / 2);
  const pad = 0.025;
  const x0 = Math.min(...xs) - pad - 0.03;
  const x1 = Math.max(...xs) + pad + 0.03;
  const y0 = Math.min(...ys) - pad;
  const y1 = Math.max(...ys) + pad;
  const W = 420;
  const s = W / (x1 - x0);
  const H = Math.round((y1 - y0) * s);
  const X = (x) => (x - x0) * s;
  const Y = (y) => (y1 - y) * s;
  const chart = svg("svg", { viewBox: `0 0 ${W} ${H}`, class: "gr-picture", role: "img" });
  chart.append(svg("title", {}, `two fingers holding a box: ${r.verdict}`));
  const defs = svg("defs");
  for (const [name, color] of Object.entries(COLORS)) {
    const marker = svg("marker", {
      id: `gr-head-${name}`,
      viewBox: "0 0 10 10",
      refX: 8,
      refY: 5,
      markerWidth: 6,
      markerHeight: 6,
      orient: "auto-start-reverse",
    });
    marker.append(svg("path", { d: "M0,0 L10,5 L0,10 z", fill: color }));
    defs.append(marker);
  }
  chart.append(defs);
  const palm = r.drawing.points.palm;
  if (palm) {
    const b1 = r.drawing.points.base1 || [x0, 0];
    const b2 = r.drawing.points.base2 || [x1, 0];
    chart.append(
      svg("rect", {
        x: X(Math.min(b1[0], b2[0]) - 0.03),
        y: Y(palm[1] + 0.015),
        width: (Math.abs(b2[0] - b1[0]) + 0.06) * s,
        height: 0.03 * s,
        rx: 4,
        class: "gr-palm",
      }),
    );
  }
  // the box, between the fingertips
  chart.append(
    svg("rect", {
      x: X(cx - r.width / 2),
      y: Y(cy + boxHeight / 2),
      width: r.width * s,
      height: boxHeight * s,
      rx: 3,
      class: "gr-box",
    }),
  );
  // friction cones: F must point into the box within atan(μ) of the inward normal
  const L = 0.05;
  r.tips.forEach((tip, i) => {
    const n = r.contacts ? r.contacts[i].normal_dir : [i === 0 ? 1 : -1, 0];
    const c = r.contacts?.[i];
    const out = c && (c.normal <= 0 || Math.abs(c.tangential) > c.limit);
    const d = Math.hypot(1, mu);
    const a = [tip[0] + (L * (n[0] - mu * n[1])) / d, tip[1] + (L * (n[1] + mu * n[0])) / d];
    const b = [tip[0] + (L * (n[0] + mu * n[1])) / d, tip[1] + (L * (n[1] - mu * n[0])) / d];
    chart.append(
      svg("path", {
        d: `M${X(tip[0])},${Y(tip[1])} L${X(a[0])},${Y(a[1])} L${X(b[0])},${Y(b[1])} z`,
        class: out ? "gr-cone out" : "gr-cone",
        opacity: 0.8,
      }),
    );
  });
  for (const rod of r.drawing.rods) {
    chart.append(
      svg("line", {
        x1: X(rod.from[0]),
        y1: Y(rod.from[1]),
        x2: X(rod.to[0]),
        y2: Y(rod.to[1]),
        class: "gr-link",
        "stroke-width": rod.name.endsWith("link1") ? 7 : 6,
      }),
    );
  }
  for (const [name, p] of Object.entries(r.drawing.points)) {
    if (name === "palm") continue;
    const radius = name.startsWith("tip") ? 4 : 5;
    chart.append(svg("circle", { cx: X(p[0]), cy: Y(p[1]), r: radius, class: "gr-joint" }));
  }
  const arrow = (from, f, color, label) => {
    const to = [from[0] + kf * f[0], from[1] + kf * f[1]];
    if (Math.hypot(to[0] - from[0], to[1] - from[1]) * s < 2) return;
    chart.append(
      svg("line", {
        x1: X(from[0]),
        y1: Y(from[1]),
        x2: X(to[0]),
        y2: Y(to[1]),
        stroke: COLORS[color],
        "stroke-width": 2.5,
        "marker-end": `url(#gr-head-${color})`,
      }),
    );
    // the label beside the arrow's middle, on its left-hand side
    const len = Math.hypot(f[0], f[1]) || 1;
    const mid = [(from[0] + to[0]) / 2, (from[1] + to[1]) / 2];
    const side = 0.012;
    const t = svg("text", {
      x: X(mid[0] - (side * f[1]) / len),
      y: Y(mid[1] + (side * f[0]) / len) + 4,
      "text-anchor": "middle",
    });
    t.textContent = label;
    chart.append(t);
  };
  if (r.forces) {
    r.forces.forEach((F, i) => arrow(r.tips[i], F, "force", `F${i + 1}`));
    // weight and net force side by side at the centre, so that both stay visible
    const dx = 0.1 * r.width;
    arrow([r.center[0] - dx, r.center[1]], r.weight, "weight", "m g");
    arrow([r.center[0] + dx, r.center[1]], r.net, "net", "net");
  }
  figure.replaceChildren(
    chart,
    el(
      "figcaption",
      {},
      ...[
        ["force", "F₁, F₂: forces of the fingertips on the box"],
        ["weight", "weight m g"],
        ["net", "net force"],
      ].map(([c, text]) =>
        el(
          "span",
          {},
          el("span", { class: "gr-swatch", style: `background:${COLORS[c]}` }),
          ` ${text}`,
        ),
      ),
      el("span", { text: `arrows: 1 N = ${formatValue(kf * 100, 2)} cm; wedges: friction cones` }),
    ),
  );
}
