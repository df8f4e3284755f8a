// LearningFlow Studio: review-page widgets (Python editor and diff views).
//
// Bundled by ../build.mjs into ONE self-contained IIFE, static/build/review.js, which
// defines `window.LFReview`. CodeMirror injects its own styles at run time, so no CSS
// file is needed. Nothing here fetches anything from the network.
//
// API (all element arguments are DOM elements the widget is appended to):
//   LFReview.mergeView(el, {original, modified, collapseUnchanged?, labels?}) -> {destroy(), view}
//   LFReview.unifiedView(el, {original, modified, collapseUnchanged?, label?}) -> {destroy(), view}
//   LFReview.editor(el, {doc, onChange?, readOnly?, label?}) -> {getValue(), setValue(t), focus(), destroy(), view}
//   LFReview.markError(handle, lineNumber, message)   (1-based line; clamped to the document)
//   LFReview.clearErrors(handle)
//   LFReview.setCspNonce(nonce)                        (only for pages with a strict style-src CSP)

import { EditorState, Annotation } from "@codemirror/state";
import { EditorView, keymap, lineNumbers, highlightSpecialChars, drawSelection } from "@codemirror/view";
import { basicSetup } from "codemirror";
import { indentWithTab } from "@codemirror/commands";
import { python } from "@codemirror/lang-python";
import { syntaxHighlighting, defaultHighlightStyle, indentUnit } from "@codemirror/language";
import { MergeView, unifiedMergeView } from "@codemirror/merge";

import { addErrorEffect, clearErrorsEffect, errorExtension } from "./errors.js";

let cspNonce = null;

function nonceExtension() {
  return cspNonce ? [EditorView.cspNonce.of(cspNonce)] : [];
}

function asText(value, name) {
  if (value === undefined || value === null) return "";
  if (typeof value !== "string") throw new TypeError(`LFReview: '${name}' must be a string`);
  return value;
}

function checkElement(element, fn) {
  if (!element || typeof element.appendChild !== "function") {
    throw new TypeError(`LFReview.${fn}: first argument must be a DOM element`);
  }
}

const sharedTheme = EditorView.baseTheme({
  "&": { fontSize: "13px", border: "1px solid #d0d7de" },
  ".cm-scroller": { fontFamily: "ui-monospace, SFMono-Regular, Menlo, Consolas, monospace" },
  "&.cm-focused": { outline: "2px solid #0969da", outlineOffset: "-1px" },
});

// Read-only Python view used by both diff views: line numbers and highlighting, no editing.
function readOnlyPython(label) {
  return [
    lineNumbers(),
    highlightSpecialChars(),
    drawSelection(),
    python(),
    syntaxHighlighting(defaultHighlightStyle, { fallback: true }),
    EditorState.readOnly.of(true),
    EditorView.editable.of(false),
    // Keep the content focusable so keyboard users can still scroll and select.
    EditorView.contentAttributes.of({ tabindex: "0", "aria-label": label, "aria-readonly": "true" }),
    sharedTheme,
    nonceExtension(),
  ];
}

// CodeMirror measures line heights only while an editor is inside the window; one created below the fold keeps its
// 14 px estimate until it is scrolled to, so its gutter (line numbers, change markers) drifts from the 18 px lines
// in screenshots and prints, and for a frame when it scrolls in. Moved into the window by a transform (which keeps
// its place in the layout: nothing around it moves) and hidden, it is measured at once, then put back.
// Returns the function that puts the element back (also called on destroy, should that come first); `after` runs
// once it is back (at once when nothing had to move).
function measureNow(element, views, after = () => {}) {
  const rect = element.getBoundingClientRect();
  const win = element.ownerDocument.defaultView || window;
  if (rect.height === 0 || (rect.top < win.innerHeight && rect.bottom > 0)) { // hidden, or in view
    after();
    return () => {};
  }
  const before = { transform: element.style.transform, visibility: element.style.visibility };
  let left = views.length;
  const restore = () => {
    if (left === -1) return;
    left = -1;
    Object.assign(element.style, before);
    after();
  };
  element.style.transform = `translateY(${-rect.top}px)`;
  element.style.visibility = "hidden";
  for (const view of views) {
    view.requestMeasure({
      read() { return null; },
      write() {
        if (left > 0 && --left === 0) restore();
      },
    });
  }
  return restore;
}

function collapseOption(value) {
  if (!value) return undefined;
  if (value === true) return { margin: 3, minSize: 4 };
  return value;
}

/** Side-by-side read-only diff: original on the left, modified on the right. */
function mergeView(element, opts = {}) {
  checkElement(element, "mergeView");
  const labels = opts.labels || {};
  const view = new MergeView({
    a: {
      doc: asText(opts.original, "original"),
      extensions: readOnlyPython(labels.original || "Original code (read-only)"),
    },
    b: {
      doc: asText(opts.modified, "modified"),
      extensions: readOnlyPython(labels.modified || "Modified code (read-only)"),
    },
    parent: element,
    highlightChanges: true,
    gutter: true,
    collapseUnchanged: collapseOption(opts.collapseUnchanged),
  });
  view.dom.classList.add("lf-merge-view");
  const restore = measureNow(element, [view.a, view.b]);
  return {
    view,
    destroy() {
      restore();
      view.destroy();
    },
  };
}

/** Unified (inline) read-only diff: the modified text with deleted chunks shown inline. */
function unifiedView(element, opts = {}) {
  checkElement(element, "unifiedView");
  const view = new EditorView({
    parent: element,
    state: EditorState.create({
      doc: asText(opts.modified, "modified"),
      extensions: [
        readOnlyPython(opts.label || "Unified diff (read-only)"),
        unifiedMergeView({
          original: asText(opts.original, "original"),
          mergeControls: false,
          highlightChanges: true,
          gutter: true,
          syntaxHighlightDeletions: true,
          collapseUnchanged: collapseOption(opts.collapseUnchanged),
        }),
      ],
    }),
  });
  view.dom.classList.add("lf-unified-view");
  const restore = measureNow(element, [view]);
  return {
    view,
    destroy() {
      restore();
      view.destroy();
    },
  };
}

// Marks transactions made by setValue so they do not call onChange.
const programmatic = Annotation.define();

/** Editable Python editor. */
function editor(element, opts = {}) {
  checkElement(element, "editor");
  const onChange = typeof opts.onChange === "function" ? opts.onChange : null;
  const extensions = [
    basicSetup, // line numbers, highlighting, bracket matching/closing, undo, search, folding ...
    python(),
    indentUnit.of("    "),
    EditorState.tabSize.of(4),
    // Tab / Shift-Tab indent. Keyboard users leave the editor with Escape then Tab
    // (or toggle tab-focus mode with Ctrl-M / Shift-Alt-M on macOS).
    keymap.of([indentWithTab]),
    EditorView.contentAttributes.of({
      "aria-label": opts.label || "Python code editor",
      "aria-multiline": "true",
    }),
    errorExtension(),
    sharedTheme,
    nonceExtension(),
    EditorView.updateListener.of((update) => {
      if (!onChange || !update.docChanged) return;
      if (update.transactions.some((tr) => tr.annotation(programmatic))) return;
      onChange(update.state.doc.toString());
    }),
  ];
  if (opts.readOnly) extensions.push(EditorState.readOnly.of(true));
  const view = new EditorView({
    parent: element,
    state: EditorState.create({ doc: asText(opts.doc, "doc"), extensions }),
  });
  view.dom.classList.add("lf-editor");
  let measured = false;
  let focusWhenMeasured = false; // a hidden element takes no focus: focus() waits until it is back
  const restore = measureNow(element, [view], () => {
    measured = true;
    if (focusWhenMeasured) view.focus();
  });
  return {
    view,
    getValue() {
      return view.state.doc.toString();
    },
    /** Replace the whole document (does not call onChange; clears error markers). */
    setValue(text) {
      view.dispatch({
        changes: { from: 0, to: view.state.doc.length, insert: asText(text, "text") },
        effects: clearErrorsEffect.of(null),
        annotations: programmatic.of(true),
      });
    },
    focus() {
      if (measured) view.focus();
      else focusWhenMeasured = true;
    },
    destroy() {
      restore();
      view.destroy();
    },
  };
}

function viewOf(handle, fn) {
  const view = handle && (handle.view || handle);
  if (!(view instanceof EditorView)) {
    throw new TypeError(`LFReview.${fn}: first argument must be a handle returned by LFReview.editor`);
  }
  return view;
}

/** Highlight a 1-based line and show `message` below it. Several errors may be marked. */
function markError(handle, lineNumber, message) {
  const view = viewOf(handle, "markError");
  const doc = view.state.doc;
  let n = Math.trunc(Number(lineNumber));
  if (!Number.isFinite(n) || n < 1) n = 1;
  if (n > doc.lines) n = doc.lines;
  const line = doc.line(n);
  view.dispatch({
    effects: [
      addErrorEffect.of({ pos: line.from, message: String(message ?? "") }),
      EditorView.scrollIntoView(line.from, { y: "center" }),
    ],
  });
}

/** Remove every error marker from the editor. */
function clearErrors(handle) {
  viewOf(handle, "clearErrors").dispatch({ effects: clearErrorsEffect.of(null) });
}

function setCspNonce(nonce) {
  cspNonce = nonce ? String(nonce) : null;
}

const LFReview = Object.freeze({
  version: "1",
  mergeView,
  unifiedView,
  editor,
  markError,
  clearErrors,
  setCspNonce,
});

window.LFReview = LFReview;
