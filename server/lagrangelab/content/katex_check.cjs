// Render every math span of a course with the KaTeX the pages use (lagrangelab lessons
// check runs this once for all spans). stdin: JSON [{tex, display}], stdout: JSON list of
// null (renders) or the KaTeX error message. Settings as web/js/tex.js, but throwOnError:
// the page would show the source in red where this reports the mistake.
"use strict";
const path = require("path");
const katex = require(path.resolve(process.argv[2]));
let input = "";
process.stdin.setEncoding("utf8");
process.stdin.on("data", (chunk) => (input += chunk));
process.stdin.on("end", () => {
  const out = JSON.parse(input).map(({ tex, display }) => {
    try {
      katex.renderToString(tex, { displayMode: display, throwOnError: true, strict: "ignore" });
      return null;
    } catch (err) {
      return String(err.message || err)
        .replace(/^KaTeX parse error: /, "")
        .replace(/\u0332/g, "");
    }
  });
  process.stdout.write(JSON.stringify(out));
});
