// Bundles js/review.js into static/build/review.js (one minified IIFE, window.LFReview) and copies plotly's
// basic bundle next to it.
// Run with `npm run build` after `npm ci` (see package.json). No network access needed.
import { build } from "esbuild";
import { existsSync, mkdirSync, readFileSync, rmSync, statSync, writeFileSync } from "node:fs";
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

// plotly's basic bundle (scatter, bar, pie: all the pages draw), 1.2 MB instead of the full 4.8 MB. Some of its
// config defaults are internet addresses (the map topojson base, which no basic trace fetches, and the cloud
// server, whose button is switched off): every such default, found by its key, is pointed at this server, and the
// build fails if any internet default is left, so nothing a page loads can reach the internet.
const OFFLINE = { topojsonURL: "/static/build/no-topojson/", plotlyServerURL: "/static/build/no-cloud" };
const plotly = join(outdir, "plotly-basic.min.js");
const npmPlotly = join(here, "node_modules", "plotly.js-basic-dist-min");
if (!existsSync(npmPlotly)) throw new Error("plotly's npm package is missing: run `npm ci` first (make assets does)");
let source = readFileSync(join(npmPlotly, "plotly-basic.min.js"), "utf8");
for (const [key, local] of Object.entries(OFFLINE)) {
  const option = new RegExp(`(\\b${key}:\\{[^}]*?dflt:")[^"]*"`);
  if (!option.test(source)) throw new Error(`plotly bundle has no default for ${key}: review OFFLINE in build.mjs`);
  source = source.replace(option, `$1${local}"`);
}
const remote = source.match(/\b(\w+):\{[^}]*?dflt:"https?:[^"]*"/);
if (remote) throw new Error(`plotly's ${remote[1]} defaults to an internet address: add it to OFFLINE in build.mjs`);
writeFileSync(plotly, source);
// The npm copy still names the internet defaults; once the offline copy is written it is removed, so the checkout
// holds no bundle that could load from the internet (`npm ci`, run before every build, puts it back).
rmSync(npmPlotly, { recursive: true, force: true });
console.log(`copied ${plotly} (${(statSync(plotly).size / 1024).toFixed(1)} KiB)`);
