// Bundles js/review.js into static/build/review.js (one minified IIFE, window.LFReview) and copies plotly's
// basic bundle next to it.
// Run with `npm run build` after `npm ci` (see package.json). No network access needed.
import { build } from "esbuild";
import { mkdirSync, readFileSync, statSync, writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const outdir = join(here, "static", "build");
mkdirSync(outdir, { recursive: true });

const outfile = join(outdir, "review.js");
await build({
  entryPoints: [join(here, "js", "review.js")],
  outfile,
  bundle: true,
  format: "iife",
  platform: "browser",
  target: ["es2020"],
  minify: true,
  legalComments: "eof",
  charset: "utf8",
  banner: {
    js: "/* LearningFlow Studio review widgets. Includes CodeMirror 6 (MIT, (c) Marijn Haverbeke and others) and Lezer (MIT). */",
  },
  logLevel: "warning",
});

const bytes = statSync(outfile).size;
console.log(`built ${outfile} (${(bytes / 1024).toFixed(1)} KiB)`);

// plotly's basic bundle (scatter, bar, pie: all the pages draw), 1.2 MB instead of the full 4.8 MB. Its defaults
// name plotly's CDN (map topojson, which no basic trace fetches) and its cloud (the button is switched off): both
// are pointed at this server, so nothing a page loads can reach the internet, whatever a chart's config says.
const OFFLINE = [
  ["https://cdn.plot.ly/un/", "/static/build/no-topojson/"],
  ["https://cloud.plotly.com/newchart", "/static/build/no-cloud"],
];
const plotly = join(outdir, "plotly-basic.min.js");
let source = readFileSync(join(here, "node_modules", "plotly.js-basic-dist-min", "plotly-basic.min.js"), "utf8");
for (const [from, to] of OFFLINE) {
  if (!source.includes(from)) throw new Error(`plotly bundle no longer names ${from}: review OFFLINE in build.mjs`);
  source = source.split(from).join(to);
}
writeFileSync(plotly, source);
console.log(`copied ${plotly} (${(statSync(plotly).size / 1024).toFixed(1)} KiB)`);
