// The "puma-constants" widget (lesson "The PUMA 560's explicit model"): Table A3 of the
// lecture beside the constants the engine finds from the link data, and the gravity
// torques g(q) as a function of the pose.
//
// GET /api/systems/puma560/puma-constants gives each constant I1…I23, Im1…Im6, g1…g5 as
// an expression of the link parameters (LaTeX), its value from the engine's data and from
// AKB's own data, the printed value and ±, the verdict and why they differ; a row opens to
// show the expression and the lecture's printed formula. The same answer carries Table A5:
// each readable printed Coriolis constant beside the engine's (fitted to the same
// trigonometric product of its b_ijk), flagged when outside the printed rounding, and what
// of that table the transcript does not let one read. POST …/puma-gravity gives g(q)
// of the engine and of the abbreviated form (derived and printed constants) at the pose
// of the sliders, and along a sweep of joint 2 or 3 for the plot.
// Options (```{widget} block): q ([q1 … q6], the engine's angles), joint (2 or 3).

import uPlot from "uplot";
import { errorText, getPumaConstants, postPumaGravity } from "../api.js";
import { el, throttle } from "../dom.js";
import { slider } from "../sliders.js";
import { tex } from "../tex.js";
import { formatValue, mountArguments, svg } from "./index.js";

const COLORS = { engine: "#3b4fd8", derived: "#2f9e44", printed: "#d8573b" };
const GROUPS = [
  ["inertial", "Inertial constants (kg m²)"],
  ["motor", "Motor inertias (kg m²)"],
  ["gravitational", "Gravitational constants (N m)"],
];
const KEY = {
  engine: "engine g(q)",
  derived: "abbreviated, derived constants",
  printed: "abbreviated, Table A3",
};
let counter = 0;

/** The difference in units of the printed ±, e.g. "2.5 ×±". */
function inUncertainties(row) {
  if (!row.uncertainty) return "";
  const k = Math.abs(row.difference) / row.uncertainty;
  return k < 0.05 ? "" : `${k < 10 ? k.toFixed(1) : Math.round(k)} × ±`;
}

function verdictBadge(row) {
  const cause = row.cause ? ` · ${row.cause}` : "";
  const text = row.verdict === "agrees" ? "agrees" : `differs${cause}`;
  return el("span", { class: `pc-badge ${row.verdict}`, text });
}

/**
 * @param {HTMLElement} node
 * @param {any} second  options, or {options, system, lesson}
 * @param {any} [third]  the system id
 */
export async function mount(node, second, third) {
  const { options, system: systemId } = mountArguments(node, second, third);
  const prefix = `pc-${++counter}`;
  const status = el("p", { class: "pc-status", role: "status", "aria-live": "polite" });
  const setBusy = (busy, text = "") => {
    status.classList.remove("error");
    status.replaceChildren(
      ...(busy ? [el("span", { class: "spinner", "aria-hidden": "true" })] : []),
      el("span", { text }),
    );
  };
  const fail = (err) => {
    status.classList.add("error");
    status.replaceChildren(el("span", { text: errorText(err) }));
  };
  const summary = el("p", { class: "pc-summary" });
  const method = el("details", { class: "pc-method" });
  const tableBox = el("div", { class: "pc-table-box" });
  const coriolisBox = el("section", { class: "pc-coriolis", "aria-label": "Table A5" });
  const gravityBox = el("section", { class: "pc-gravity", "aria-label": "gravity torques" });
  node.classList.add("widget-box");
  node.replaceChildren(
    el("h3", { class: "pc-title", text: "The abbreviated constants: found, and compared" }),
    status,
    summary,
    method,
    tableBox,
    coriolisBox,
    gravityBox,
  );
  setBusy(true, "Matching the abbreviated form against the engine's D(q) and g(q)…");

  let data;
  try {
    data = await getPumaConstants(systemId);
  } catch (err) {
    fail(err);
    return;
  }
  setBusy(false);

  // --- summary and method ---------------------------------------------------------------
  const rows = data.constants;
  const agree = rows.filter((r) => r.verdict === "agrees").length;
  const causes = new Map();
  for (const r of rows.filter((r) => r.verdict === "differs")) {
    causes.set(r.cause, [...(causes.get(r.cause) || []), r.name]);
  }
  summary.replaceChildren(
    el("strong", { text: `${agree} of ${rows.length} constants agree` }),
    ` with the printed table within its ±. ${rows.length - agree} differ: `,
    [...causes.entries()].map(([c, names]) => `${c} (${names.join(", ")})`).join("; "),
    ". Open a row for the expression and the lecture's printed formula.",
  );
  const entryList = el("div", { class: "pc-entries" });
  for (const e of data.entries) entryList.append(tex(e.latex, { display: true }));
  const others = Object.entries(data.other_entries);
  const othersOk = others.every(([, ok]) => ok);
  method.append(
    el("summary", { text: "How the constants were found" }),
    el(
      "p",
      {},
      "Each entry below is matched against the engine's, written as a polynomial in cos qᵢ " +
        `and sin qᵢ with sin² = 1 − cos²: ${data.equations} coefficient equations, all ` +
        "satisfied exactly. " +
        (othersOk
          ? `The other ${others.length} entries of D are combinations of the same constants.`
          : "Some other entries of D are not combinations of these constants."),
    ),
    el("ul", {}, ...data.assumptions.map((a) => el("li", { text: a }))),
    entryList,
  );

  // --- the table ------------------------------------------------------------------------
  const table = el("table", { class: "pc-table" });
  table.append(
    el("caption", {
      text:
        "Printed: Table A3 of the lecture. Engine: from the system's link parameters. " +
        "Difference: engine − printed, and below it how many printed ± that is. " +
        "Open a constant for its expression and the lecture's formula.",
    }),
    el(
      "thead",
      {},
      el(
        "tr",
        {},
        ...["Constant", "Printed", "Engine", "Difference", "Verdict"].map((h) =>
          el("th", { scope: "col", text: h }),
        ),
      ),
    ),
  );
  for (const [group, title] of GROUPS) {
    const body = el("tbody", {});
    body.append(
      el("tr", { class: "pc-group" }, el("th", { colspan: "5", scope: "rowgroup", text: title })),
    );
    for (const row of rows.filter((r) => r.group === group)) {
      const detailId = `${prefix}-${row.name}`;
      const toggle = el("button", {
        type: "button",
        class: "pc-toggle",
        "aria-expanded": "false",
        "aria-controls": detailId,
        title: `show how ${row.name} was found`,
      });
      toggle.append(tex(row.latex));
      const diff = el(
        "td",
        { class: "pc-num" },
        formatValue(row.difference),
        el("span", { class: "pc-units", text: inUncertainties(row) }),
      );
      const tr = el(
        "tr",
        { class: `pc-row ${row.verdict}`, "data-constant": row.name },
        el("th", { scope: "row" }, toggle),
        el("td", {
          class: "pc-num",
          text: `${formatValue(row.printed)} ± ${formatValue(row.uncertainty, 2)}`,
        }),
        el("td", { class: "pc-num", text: formatValue(row.engine) }),
        diff,
        el("td", {}, verdictBadge(row)),
      );
      // why a constant differs is the point of the table: always shown, under its row
      const why =
        row.verdict === "differs"
          ? el(
              "tr",
              { class: "pc-why-row" },
              el("td", { colspan: "5", class: "pc-why", text: row.explanation }),
            )
          : null;
      const detail = el("tr", { class: "pc-detail", id: detailId, hidden: "" });
      const cell = el("td", { colspan: "5" });
      detail.append(cell);
      let filled = false;
      toggle.addEventListener("click", () => {
        const open = detail.hidden;
        detail.hidden = !open;
        toggle.setAttribute("aria-expanded", String(open));
        if (open && !filled) {
          filled = true;
          fillDetail(cell, row);
        }
      });
      body.append(...[tr, why, detail].filter(Boolean));
    }
    table.append(body);
  }
  tableBox.replaceChildren(table);
  fillCoriolis(coriolisBox, data);

  // --- gravity at a pose ----------------------------------------------------------------
  mountGravity(gravityBox, systemId, options, prefix, fail);
}

/** The printed digits' rounding: "agrees" when |engine − printed| ≤ half a last digit. */
function coriolisBadge(verdict) {
  return el("span", { class: `pc-badge ${verdict}`, text: verdict });
}

/** The printed number with its own digits ("0.60", "2.50×10⁻³") and its rounding. */
function printedNumber(r) {
  const [m, e] = r.printed_text.toLowerCase().split("e");
  const sup = (x) => x.replace(/[-0-9]/g, (c) => "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"["-0123456789".indexOf(c)]);
  const text = (e ? `${m}×10${sup(String(Number(e)))}` : m).replace(/^-/, "−");
  return `${text} ± ${formatValue(r.rounding, 1)}`;
}

/** How far AKB's value is from the printed one: a percentage, or a factor when large. */
function offBy(r) {
  if (!r.printed) return "";
  const ratio = r.akb / r.printed;
  if (Math.abs(ratio) > 10) return ` ×${Math.round(ratio)}`;
  const rel = 100 * (ratio - 1);
  return Math.abs(rel) < 0.05 ? "" : ` ${rel > 0 ? "+" : "−"}${Math.abs(rel).toFixed(1)} %`;
}

/**
 * Table A5: each printed constant of a numeric ("≈") line beside the engine's constant for
 * the same trigonometric product (least squares of the engine's b_ijk over a grid of poses).
 * @param {HTMLElement} box
 * @param {any} data  the puma-constants payload
 */
function fillCoriolis(box, data) {
  const rows = data.coriolis || [];
  const differs = rows.filter((r) => r.verdict_akb === "differs").length;
  const table = el("table", { class: "pc-table pc-coriolis-table" });
  const head = ["Line (as labelled)", "Entry", "Term", "Printed", "Engine", "AKB data", "Verdict"];
  table.append(
    el("caption", {
      text:
        "Table A5's numeric lines. Entry: the b_ijk (coefficient of q̇j q̇k in τi, j < k) " +
        "nearest to the printed line — the transcript's labels are renumbered. Engine and " +
        "AKB data: the constant that multiplies the same product in the engine's b_ijk, " +
        "for each parameter set. Verdict (AKB data; engine data in brackets): differs when " +
        "the constant is outside the rounding of the printed digits.",
    }),
    el("thead", {}, el("tr", {}, ...head.map((h) => el("th", { scope: "col", text: h })))),
  );
  const body = el("tbody", {});
  let last = "";
  for (const r of rows) {
    const first = r.label !== last;
    last = r.label;
    body.append(
      el(
        "tr",
        { class: `pc-row ${r.verdict_akb}`, "data-entry": r.entry },
        el("td", { text: first ? r.label : "" }),
        el("td", {}, first ? tex(`b_{${r.entry.slice(1)}}`) : ""),
        el("td", {}, tex(r.factor)),
        el("td", { class: "pc-num", text: printedNumber(r) }),
        el("td", { class: "pc-num", text: formatValue(r.engine, 4) }),
        el(
          "td",
          { class: "pc-num" },
          formatValue(r.akb, 4),
          el("span", { class: "pc-units", text: offBy(r) }),
        ),
        el(
          "td",
          {},
          coriolisBadge(r.verdict_akb),
          el("span", { class: "pc-units", text: ` (${r.verdict_engine})` }),
        ),
      ),
    );
    // an OCR repair is said where it is made, under its row
    if (r.garbled) {
      body.append(
        el(
          "tr",
          { class: "pc-why-row" },
          el("td", { colspan: "7", class: "pc-why", text: `OCR: ${r.garbled}` }),
        ),
      );
    }
  }
  table.append(body);
  box.replaceChildren(
    el("h4", { text: "Table A5: the Coriolis constants b_ijk" }),
    el(
      "p",
      { class: "pc-summary" },
      el("strong", { text: `${differs} of ${rows.length} printed constants differ` }),
      " from the engine's (AKB's data) beyond the rounding of their digits.",
    ),
    el("div", { class: "pc-table-box" }, table),
    el(
      "details",
      { class: "pc-method" },
      el("summary", { text: "What of Table A5 the transcript does not let one read" }),
      el("ul", {}, ...(data.coriolis_unread || []).map((t) => el("li", { text: t }))),
    ),
  );
}

/** The open row: derived expression, AKB's value, the printed formula and its check. */
function fillDetail(cell, row) {
  const parts = [
    ...(row.verdict === "agrees" ? [el("p", { text: `Agrees: ${row.explanation}.` })] : []),
    el("p", { class: "pc-label", text: "Derived from the engine's D(q) and g(q):" }),
    tex(`${row.latex} = ${row.expression}`, { display: true }),
    el(
      "p",
      {},
      `Engine's parameter set: ${formatValue(row.engine, 4)}; AKB's own link data (the ` +
        `data file's akb86 set, carried into the engine's frames): ${formatValue(row.akb, 4)}.`,
    ),
  ];
  if (row.drivers.length) {
    parts.push(
      el(
        "p",
        { class: "pc-drivers" },
        "Parameters in which the two sets differ: ",
        row.drivers
          .map(
            (d) =>
              `${d.parameter} ${formatValue(d.engine)} → ${formatValue(d.akb)} ` +
              `(moves it by ${formatValue(d.effect, 2)})`,
          )
          .join("; "),
        ".",
      ),
    );
  }
  if (row.formula) {
    parts.push(
      el("p", { class: "pc-label", text: "The lecture prints (in AKB's names and frames):" }),
      tex(`${row.latex} = ${row.formula}`, { display: true }),
    );
    if (row.formula_value !== null) {
      const same = Math.abs(row.formula_value - row.akb) <= 1e-9 * Math.max(1, Math.abs(row.akb));
      let verdict = " — the derived value.";
      if (!same) {
        verdict =
          `, not the derived ${formatValue(row.akb, 4)}: the printed formula is wrong` +
          (row.formula_fix
            ? `. The single change ${row.formula_fix} makes it exact (an OCR slip).`
            : "; no single-symbol change repairs it (garbled in the transcript).");
      }
      parts.push(
        el(
          "p",
          { class: same ? "pc-ok" : "pc-off" },
          `With AKB's data it gives ${formatValue(row.formula_value, 4)}${verdict}`,
        ),
      );
    }
  } else {
    parts.push(el("p", { class: "pc-label", text: "The lecture prints no formula for it." }));
  }
  cell.replaceChildren(...parts);
}

/** Sliders for the pose, bars of g_i(q) and a sweep plot. */
function mountGravity(box, systemId, options, prefix, fail) {
  const q = (options.q || [0, 0.6, -0.9, 0, 0.5, 0]).map(Number);
  let joint = Number(options.joint) === 3 ? 3 : 2;
  const status = el("p", { class: "pc-status", role: "status", "aria-live": "polite" });
  const bars = el("figure", { class: "pc-bars" });
  const plotBox = el("figure", { class: "pc-plot" });
  const readout = el("p", { class: "pc-readout" });
  const controls = el(
    "fieldset",
    { class: "pc-controls" },
    el("legend", { text: "Pose (the engine's angles)" }),
  );
  for (const k of [2, 3, 5]) {
    const s = slider(
      {
        name: `q${k}`,
        latex: `q_${k}`,
        unit: "rad",
        description: k === 5 ? "wrist bend" : k === 2 ? "shoulder" : "elbow",
        min: -Math.PI,
        max: Math.PI,
        value: q[k - 1],
      },
      prefix,
      (_name, value) => {
        q[k - 1] = value;
        update();
      },
    );
    controls.append(s.element);
  }
  const sweepPick = el("select", {
    id: `${prefix}-sweep`,
    "aria-label": "joint swept in the plot",
  });
  for (const j of [2, 3]) {
    const o = el("option", { value: String(j), text: `sweep q${j}` });
    if (j === joint) o.setAttribute("selected", "");
    sweepPick.append(o);
  }
  sweepPick.addEventListener("change", () => {
    joint = Number(/** @type {HTMLSelectElement} */ (sweepPick).value);
    update();
  });
  controls.append(
    el("label", { class: "pc-sweep", for: `${prefix}-sweep`, text: "Plot: " }),
    sweepPick,
  );
  box.replaceChildren(
    el("h4", { text: "Gravity torques g(q) as the arm moves" }),
    el("p", {
      class: "pc-note",
      text:
        "Bars: the engine's g(q) (blue), the abbreviated form with the derived constants " +
        "(green) and with Table A3's printed constants (orange). The lecture's q2, q3 are " +
        "these minus 180°.",
    }),
    el("div", { class: "pc-gravity-grid" }, controls, el("div", {}, bars, plotBox)),
    status,
    readout,
  );

  const axis = { stroke: "#555", grid: { stroke: "#eee" }, ticks: { stroke: "#ddd" } };
  const width = () => Math.max(260, Math.floor(plotBox.clientWidth || 380));
  const plot = new uPlot(
    {
      title: "g₂ and g₃ along the sweep (N m)",
      width: width(),
      height: 220,
      scales: { x: { time: false } },
      legend: { live: false },
      axes: [{ ...axis, label: "angle (rad)" }, { ...axis, size: 50 }],
      series: [
        { label: "q" },
        { label: "g₂ engine", stroke: COLORS.engine, width: 2 },
        { label: "g₃ engine", stroke: COLORS.derived, width: 2 },
        { label: "g₂ printed A3", stroke: COLORS.printed, width: 1.5, dash: [6, 4] },
        { label: "g₃ printed A3", stroke: "#ae3ec9", width: 1.5, dash: [6, 4] },
        {
          label: "pose",
          stroke: "#222",
          width: 0,
          paths: () => null,
          points: { show: true, size: 8, fill: "#222" },
        },
      ],
    },
    [[], [], [], [], [], []],
    plotBox,
  );
  new ResizeObserver(() => plot.setSize({ width: width(), height: 220 })).observe(box);

  /** @type {AbortController | null} */
  let inflight = null;
  const run = async () => {
    inflight?.abort();
    const controller = new AbortController();
    inflight = controller;
    status.replaceChildren(
      el("span", { class: "spinner", "aria-hidden": "true" }),
      el("span", { text: "Evaluating g(q)…" }),
    );
    try {
      const body = { q, joint, points: 121 };
      const r = await postPumaGravity(systemId, body, { signal: controller.signal });
      if (controller.signal.aborted) return;
      status.replaceChildren();
      drawBars(bars, r);
      const s = r.sweep;
      const at = q[joint - 1];
      const marker = s.angle.map((a, k) =>
        Math.abs(a - at) <= (s.angle[1] - s.angle[0]) / 2 ? s.engine[k][1] : null,
      );
      plot.setData([
        s.angle,
        s.engine.map((g) => g[1]),
        s.engine.map((g) => g[2]),
        s.printed.map((g) => g[1]),
        s.printed.map((g) => g[2]),
        marker,
      ]);
      const gap = Math.max(...r.engine.map((g, i) => Math.abs(g - r.abbreviated[i])));
      const off = Math.max(...r.engine.map((g, i) => Math.abs(g - r.printed[i])));
      readout.replaceChildren(
        `g(q) = (${r.engine.map((g) => formatValue(g)).join(", ")}) N m. `,
        "The abbreviated form with the derived constants matches it to ",
        `${formatValue(gap, 2)} N m; `,
        `with the printed constants it is off by up to ${formatValue(off, 2)} N m (mostly g₂: `,
        `${formatValue(r.constants.g2)} derived vs −8.44 printed).`,
      );
    } catch (err) {
      if (!controller.signal.aborted) fail(err);
    }
  };
  const update = throttle(run, 120);
  run();
}

/** Grouped bars: for each joint the engine's g_i and the two abbreviated forms. */
function drawBars(figure, r) {
  const W = 420;
  const H = 150;
  const pad = { l: 44, r: 8, t: 10, b: 26 };
  const all = [...r.engine, ...r.abbreviated, ...r.printed];
  const span = Math.max(1, ...all.map(Math.abs));
  // the axis spans the values (at least a tenth of the largest on either side of 0)
  const top = Math.max(...all, 0.1 * span);
  const bottom = Math.min(...all, -0.1 * span);
  const y = (v) => pad.t + ((top - v) / (top - bottom)) * (H - pad.t - pad.b);
  const slot = (W - pad.l - pad.r) / 6;
  const bw = slot / 4.2;
  const chart = svg("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", class: "pc-bar-chart" });
  chart.append(
    svg("title", {}, "gravity torques of the six joints"),
    svg("line", { x1: pad.l, x2: W - pad.r, y1: y(0), y2: y(0), class: "pc-axis" }),
  );
  for (const v of [top, bottom].filter((v) => Math.abs(v) > 0.2 * span)) {
    const t = svg("text", { x: pad.l - 4, y: y(v) + 4, "text-anchor": "end", class: "pc-tick" });
    t.textContent = formatValue(v, 2);
    chart.append(t);
  }
  const series = [
    ["engine", r.engine],
    ["derived", r.abbreviated],
    ["printed", r.printed],
  ];
  for (let i = 0; i < 6; i++) {
    const x0 = pad.l + i * slot + slot / 2 - 1.5 * bw;
    series.forEach(([name, values], k) => {
      const v = values[i];
      const rect = svg("rect", {
        x: x0 + k * bw,
        y: Math.min(y(v), y(0)),
        width: bw - 1,
        height: Math.max(0.5, Math.abs(y(v) - y(0))),
        fill: COLORS[name],
      });
      rect.append(svg("title", {}, `g${i + 1} ${name}: ${formatValue(v)} N m`));
      chart.append(rect);
    });
    const label = svg("text", {
      x: pad.l + i * slot + slot / 2,
      y: H - 8,
      "text-anchor": "middle",
      class: "pc-tick",
    });
    label.textContent = `g${i + 1}`;
    chart.append(label);
  }
  figure.replaceChildren(
    chart,
    el(
      "figcaption",
      {},
      ...series.map(([name]) =>
        el(
          "span",
          { class: "pc-key" },
          el("span", { class: "pc-swatch", style: `background:${COLORS[name]}` }),
          ` ${KEY[name]}`,
        ),
      ),
    ),
  );
}

