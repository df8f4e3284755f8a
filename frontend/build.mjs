// Bundles js/review.js into static/build/review.js (one minified IIFE, window.LFReview).
// Run with `npm run build` after `npm ci` (see package.json). No network access needed.
import { build } from "esbuild";
import { mkdirSync, statSync } from "node:fs";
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
