// Bundles js/review.js into static/build/review.js (one minified IIFE, window.LFReview) and copies plotly's
// basic bundle next to it.
// Run with `npm run build` after `npm ci` (see package.json). No network access needed.
import { build } from "esbuild";
import { copyFileSync, mkdirSync, statSync } from "node:fs";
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

// plotly's basic bundle (scatter, bar, pie: all the pages draw), 1.2 MB instead of the full 4.8 MB
const plotly = join(outdir, "plotly-basic.min.js");
copyFileSync(join(here, "node_modules", "plotly.js-basic-dist-min", "plotly-basic.min.js"), plotly);
console.log(`copied ${plotly} (${(statSync(plotly).size / 1024).toFixed(1)} KiB)`);
